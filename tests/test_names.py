"""The controller names come from one table in the core (uwml_core::control::ControllerKind)."""

import uwml
from uwml.commands import compare


def test_controller_kinds_are_the_cores_table() -> None:
    assert uwml.controller_kinds() == [
        ("astsmc-eso", "ASTSMC-ESO"),
        ("smc-eso", "SMC-ESO"),
        ("smc", "SMC"),
        ("afsmc", "AFSMC"),
    ]


def test_compare_labels_come_from_the_table() -> None:
    labels = {label for _, label in uwml.controller_kinds()}
    assert set(compare.CONTROLLERS) == labels
    assert compare.RANKED == ("SMC", "AFSMC", "ASTSMC-ESO")


def test_every_name_and_label_is_accepted_by_simulate_batch() -> None:
    for name, label in uwml.controller_kinds():
        for spelling in (name, label):
            (r,) = uwml.simulate_batch(
                [{"controller": spelling, "scenario": "paper-sim", "duration": 2.5}],
                progress=False,
            )
            assert r is not None

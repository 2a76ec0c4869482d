# Type stubs of the private extension module, checked by `python -m mypy.stubtest uwml._uwml`.
from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal, final

import numpy as np
import numpy.typing as npt

__version__: str

def run_program(name: str, args: list[str]) -> int: ...
def programs() -> list[str]: ...

# --- leg model and trajectories (crates/uwml_py/src/model.rs) ---
_F64 = np.ndarray[tuple[int, ...], np.dtype[np.float64]]
_ArrayLike = npt.ArrayLike

@final
class LegModel:
    """The paper's 3-joint leg (docs/conventions.md): kinematics and rigid-body dynamics."""
    def __new__(
        cls,
        *,
        lengths: _ArrayLike | None = None,
        masses: _ArrayLike | None = None,
        coms: _ArrayLike | None = None,
        inertias: _ArrayLike | None = None,
        g: float | None = None,
    ) -> LegModel: ...
    @property
    def lengths(self) -> _F64: ...
    @property
    def masses(self) -> _F64: ...
    @property
    def coms(self) -> _F64: ...
    @property
    def inertias(self) -> _F64: ...
    @property
    def g(self) -> float: ...
    def fk(self, q: _ArrayLike) -> _F64: ...
    def ik(self, p: _ArrayLike) -> _F64: ...
    def jacobian(self, q: _ArrayLike) -> _F64: ...
    def jacobian_dot_qdot(self, q: _ArrayLike, dq: _ArrayLike) -> _F64: ...
    def mass_matrix(self, q: _ArrayLike) -> _F64: ...
    def coriolis_matrix(self, q: _ArrayLike, dq: _ArrayLike) -> _F64: ...
    def coriolis_vector(self, q: _ArrayLike, dq: _ArrayLike) -> _F64: ...
    def gravity(self, q: _ArrayLike) -> _F64: ...
    def inverse_dynamics(self, q: _ArrayLike, dq: _ArrayLike, ddq: _ArrayLike) -> _F64: ...
    def link_pose(self, q: _ArrayLike, i: int) -> tuple[_F64, _F64]: ...

@final
class Gait:
    """The reference gait (docs/scenarios.md): eq. (37) cycloid mapped to joint space."""
    def __new__(
        cls,
        *,
        s0: float | None = None,
        h0: float | None = None,
        period: float | None = None,
        t_m: float | None = None,
        z0: float | None = None,
        y0: float | None = None,
    ) -> Gait: ...
    @property
    def s0(self) -> float: ...
    @property
    def h0(self) -> float: ...
    @property
    def period(self) -> float: ...
    @property
    def t_m(self) -> float: ...
    @property
    def z0(self) -> float: ...
    @property
    def y0(self) -> float: ...
    @property
    def leg(self) -> LegModel: ...
    def foot(self, t: float) -> tuple[_F64, _F64, _F64]: ...
    def joint_ref(self, t: float) -> tuple[_F64, _F64, _F64]: ...
    def sample(self, t: _ArrayLike) -> tuple[_F64, _F64, _F64]: ...
    def sample_foot(self, t: _ArrayLike) -> tuple[_F64, _F64, _F64]: ...

@final
class QuinticMove:
    """Quintic joint-space move at rest at both ends (the approach move of docs/scenarios.md)."""
    def __new__(cls, q0: _ArrayLike, q1: _ArrayLike, duration: float) -> QuinticMove: ...
    @property
    def start(self) -> _F64: ...
    @property
    def end(self) -> _F64: ...
    @property
    def duration(self) -> float: ...
    def eval(self, t: float) -> tuple[_F64, _F64, _F64]: ...
    def sample(self, t: _ArrayLike) -> tuple[_F64, _F64, _F64]: ...

# --- controllers and simulation (crates/uwml_py/src/control.rs, sim.rs) ---

_ObserverInit = Literal["measured", "zero"]
# A per-joint parameter: one value for all three joints, or three values.
_Joint = float | Sequence[float] | npt.NDArray[np.float64]

@final
class AstSmcEsoParams:
    """ASTSMC-ESO parameters (docs/control.md): table3() / table6(); replace(**changes) validates."""
    def __new__(cls) -> AstSmcEsoParams: ...
    @staticmethod
    def table3() -> AstSmcEsoParams: ...
    @staticmethod
    def table6() -> AstSmcEsoParams: ...
    @staticmethod
    def fields() -> list[str]: ...
    def replace(
        self,
        *,
        h: float = ...,
        omega0: float = ...,
        lambda1: _Joint = ...,
        k10: _Joint = ...,
        k20: _Joint = ...,
        alpha0: _Joint = ...,
        beta0: _Joint = ...,
        t_lp: _Joint = ...,
        a: _Joint = ...,
        l0: _Joint = ...,
        rho0: _Joint = ...,
        gamma: _Joint = ...,
        delta0: _Joint = ...,
        epsilon: _Joint = ...,
        observer_init: _ObserverInit = ...,
        delay_periods: int = ...,
        tau_max: _Joint | None = ...,
    ) -> AstSmcEsoParams:
        """A validated copy with the given fields changed (keyword only; units: h [s], omega0 [rad/s], lambda1 [1/s], k10 [1/s], k20 [1/s²], alpha0 [rad^½/s^3/2], beta0 [rad/s³], t_lp [s], a [1], l0 [1], rho0 [1/s], gamma [1/s²], delta0 [1], epsilon [1]). A joint field takes a scalar (all joints) or 3 values."""
        ...
    @property
    def h(self) -> float: ...
    @property
    def omega0(self) -> float: ...
    @property
    def lambda1(self) -> _F64: ...
    @property
    def k10(self) -> _F64: ...
    @property
    def k20(self) -> _F64: ...
    @property
    def alpha0(self) -> _F64: ...
    @property
    def beta0(self) -> _F64: ...
    @property
    def t_lp(self) -> _F64: ...
    @property
    def a(self) -> _F64: ...
    @property
    def l0(self) -> _F64: ...
    @property
    def rho0(self) -> _F64: ...
    @property
    def gamma(self) -> _F64: ...
    @property
    def delta0(self) -> _F64: ...
    @property
    def epsilon(self) -> _F64: ...
    @property
    def observer_init(self) -> _ObserverInit: ...
    @property
    def delay_periods(self) -> int: ...
    @property
    def tau_max(self) -> _F64 | None: ...

@final
class SmcEsoParams:
    """SMC-ESO parameters (eqs. 17–19); table6() = SMC's Table 6 gains, omega0 = 60."""
    def __new__(cls) -> SmcEsoParams: ...
    @staticmethod
    def table6() -> SmcEsoParams: ...
    @staticmethod
    def fields() -> list[str]: ...
    def replace(
        self,
        *,
        h: float = ...,
        omega0: float = ...,
        lambda1: _Joint = ...,
        lambda2: _Joint = ...,
        lambda_r: _Joint = ...,
        delta: _Joint = ...,
        observer_init: _ObserverInit = ...,
        delay_periods: int = ...,
        tau_max: _Joint | None = ...,
    ) -> SmcEsoParams:
        """A validated copy with the given fields changed (keyword only; units: h [s], omega0 [rad/s], lambda1 [1/s], lambda2 [1/s], lambda_r [rad/s²], delta [rad/s]). A joint field takes a scalar (all joints) or 3 values."""
        ...
    @property
    def h(self) -> float: ...
    @property
    def omega0(self) -> float: ...
    @property
    def lambda1(self) -> _F64: ...
    @property
    def lambda2(self) -> _F64: ...
    @property
    def lambda_r(self) -> _F64: ...
    @property
    def delta(self) -> _F64: ...
    @property
    def observer_init(self) -> _ObserverInit: ...
    @property
    def delay_periods(self) -> int: ...
    @property
    def tau_max(self) -> _F64 | None: ...

@final
class SmcParams:
    """SMC parameters (eq. 40, boundary layer); table6()."""
    def __new__(cls) -> SmcParams: ...
    @staticmethod
    def table6() -> SmcParams: ...
    @staticmethod
    def fields() -> list[str]: ...
    def replace(
        self,
        *,
        h: float = ...,
        lambda1: _Joint = ...,
        lambda2: _Joint = ...,
        lambda_r: _Joint = ...,
        delta: _Joint = ...,
        delay_periods: int = ...,
        tau_max: _Joint | None = ...,
    ) -> SmcParams:
        """A validated copy with the given fields changed (keyword only; units: h [s], lambda1 [1/s], lambda2 [N·m·s/rad], lambda_r [N·m], delta [rad/s]). A joint field takes a scalar (all joints) or 3 values."""
        ...
    @property
    def h(self) -> float: ...
    @property
    def lambda1(self) -> _F64: ...
    @property
    def lambda2(self) -> _F64: ...
    @property
    def lambda_r(self) -> _F64: ...
    @property
    def delta(self) -> _F64: ...
    @property
    def delay_periods(self) -> int: ...
    @property
    def tau_max(self) -> _F64 | None: ...

@final
class AfsmcParams:
    """AFSMC parameters (eqs. 41–44); table6()."""
    def __new__(cls) -> AfsmcParams: ...
    @staticmethod
    def table6() -> AfsmcParams: ...
    @staticmethod
    def fields() -> list[str]: ...
    def replace(
        self,
        *,
        h: float = ...,
        lambda1: _Joint = ...,
        lambda2: _Joint = ...,
        gamma: _Joint = ...,
        widths: _Joint = ...,
        theta_max: _Joint = ...,
        delay_periods: int = ...,
        tau_max: _Joint | None = ...,
    ) -> AfsmcParams:
        """A validated copy with the given fields changed (keyword only; units: h [s], lambda1 [1/s], lambda2 [N·m·s/rad], gamma [N·m/rad], widths [rad/s], theta_max [N·m]). A joint field takes a scalar (all joints) or 3 values."""
        ...
    @property
    def h(self) -> float: ...
    @property
    def lambda1(self) -> _F64: ...
    @property
    def lambda2(self) -> _F64: ...
    @property
    def gamma(self) -> _F64: ...
    @property
    def widths(self) -> _F64: ...
    @property
    def theta_max(self) -> _F64: ...
    @property
    def delay_periods(self) -> int: ...
    @property
    def tau_max(self) -> _F64 | None: ...

@final
class AstSmcEso:
    """ASTSMC-ESO on the paper's rigid nominal model (default Table 3)."""
    def __new__(cls, params: AstSmcEsoParams | None = None) -> AstSmcEso: ...
    def step(
        self,
        q: _ArrayLike,
        dq: _ArrayLike,
        q_ref: _ArrayLike,
        dq_ref: _ArrayLike,
        ddq_ref: _ArrayLike,
    ) -> _F64: ...
    def step_into(
        self,
        out: _F64,
        q: _ArrayLike,
        dq: _ArrayLike,
        q_ref: _ArrayLike,
        dq_ref: _ArrayLike,
        ddq_ref: _ArrayLike,
    ) -> None: ...
    def step_tuple(
        self,
        q: _ArrayLike,
        dq: _ArrayLike,
        q_ref: _ArrayLike,
        dq_ref: _ArrayLike,
        ddq_ref: _ArrayLike,
    ) -> tuple[float, float, float]: ...
    def reset(self) -> None: ...
    @property
    def params(self) -> AstSmcEsoParams: ...
    @property
    def x_hat(self) -> _F64: ...
    @property
    def L(self) -> _F64: ...

@final
class SmcEso:
    """SMC-ESO on the paper's rigid nominal model (default SmcEsoParams.table6())."""
    def __new__(cls, params: SmcEsoParams | None = None) -> SmcEso: ...
    def step(
        self,
        q: _ArrayLike,
        dq: _ArrayLike,
        q_ref: _ArrayLike,
        dq_ref: _ArrayLike,
        ddq_ref: _ArrayLike,
    ) -> _F64: ...
    def step_into(
        self,
        out: _F64,
        q: _ArrayLike,
        dq: _ArrayLike,
        q_ref: _ArrayLike,
        dq_ref: _ArrayLike,
        ddq_ref: _ArrayLike,
    ) -> None: ...
    def step_tuple(
        self,
        q: _ArrayLike,
        dq: _ArrayLike,
        q_ref: _ArrayLike,
        dq_ref: _ArrayLike,
        ddq_ref: _ArrayLike,
    ) -> tuple[float, float, float]: ...
    def reset(self) -> None: ...
    @property
    def params(self) -> SmcEsoParams: ...
    @property
    def x_hat(self) -> _F64: ...

@final
class Smc:
    """SMC with boundary layer (default Table 6)."""
    def __new__(cls, params: SmcParams | None = None) -> Smc: ...
    def step(
        self,
        q: _ArrayLike,
        dq: _ArrayLike,
        q_ref: _ArrayLike,
        dq_ref: _ArrayLike,
        ddq_ref: _ArrayLike,
    ) -> _F64: ...
    def step_into(
        self,
        out: _F64,
        q: _ArrayLike,
        dq: _ArrayLike,
        q_ref: _ArrayLike,
        dq_ref: _ArrayLike,
        ddq_ref: _ArrayLike,
    ) -> None: ...
    def step_tuple(
        self,
        q: _ArrayLike,
        dq: _ArrayLike,
        q_ref: _ArrayLike,
        dq_ref: _ArrayLike,
        ddq_ref: _ArrayLike,
    ) -> tuple[float, float, float]: ...
    def reset(self) -> None: ...
    @property
    def params(self) -> SmcParams: ...

@final
class Afsmc:
    """AFSMC (default Table 6)."""
    def __new__(cls, params: AfsmcParams | None = None) -> Afsmc: ...
    def step(
        self,
        q: _ArrayLike,
        dq: _ArrayLike,
        q_ref: _ArrayLike,
        dq_ref: _ArrayLike,
        ddq_ref: _ArrayLike,
    ) -> _F64: ...
    def step_into(
        self,
        out: _F64,
        q: _ArrayLike,
        dq: _ArrayLike,
        q_ref: _ArrayLike,
        dq_ref: _ArrayLike,
        ddq_ref: _ArrayLike,
    ) -> None: ...
    def step_tuple(
        self,
        q: _ArrayLike,
        dq: _ArrayLike,
        q_ref: _ArrayLike,
        dq_ref: _ArrayLike,
        ddq_ref: _ArrayLike,
    ) -> tuple[float, float, float]: ...
    def reset(self) -> None: ...
    @property
    def params(self) -> AfsmcParams: ...

_Controller = AstSmcEso | SmcEso | Smc | Afsmc
_Params = AstSmcEsoParams | SmcEsoParams | SmcParams | AfsmcParams

@final
class Finding:
    """A violated condition of Theorem 2 on one joint (a warning, not a refusal)."""
    @property
    def condition(self) -> str: ...
    @property
    def joint(self) -> int: ...
    @property
    def detail(self) -> str: ...

def validate_gains(params: _Params | _Controller) -> list[Finding]: ...

@final
class SimResult:
    """One row per control step k (t_k = k h) and the scenario's metrics (docs/api.md)."""
    @property
    def scenario(self) -> str: ...
    @property
    def controller(self) -> str: ...
    @property
    def h(self) -> float: ...
    @property
    def window(self) -> tuple[float, float]: ...
    @property
    def t(self) -> _F64: ...
    @property
    def q(self) -> _F64: ...
    @property
    def dq(self) -> _F64: ...
    @property
    def q_ref(self) -> _F64: ...
    @property
    def tau(self) -> _F64: ...
    @property
    def foot(self) -> _F64: ...
    @property
    def foot_ref(self) -> _F64: ...
    @property
    def x3_hat(self) -> _F64: ...
    @property
    def L(self) -> _F64: ...
    def __len__(self) -> int: ...
    def metrics(self) -> dict[str, _F64]: ...
    def window_metrics(self) -> list[dict[str, Any]]: ...

def simulate(
    controller: _Controller | _Params,
    scenario: str = "paper-sim",
    duration: float | None = None,
    seed: int = 0,
) -> SimResult: ...
def scenarios() -> list[str]: ...

# --- Underwater, rig and batch runs (crates/uwml_py/src/batch.rs) ---
def simulate_batch(
    runs: list[dict[str, Any]],
    *,
    record: bool = True,
    progress: bool = True,
    threads: int | None = None,
) -> list[dict[str, Any]]: ...
def read_bench(path: str) -> dict[str, Any]: ...
def paper_experiment_bench_toml() -> str: ...
def bench_effects() -> list[str]: ...
def underwater_terms(
    q: _ArrayLike,
    dq: _ArrayLike,
    pressure_mpa: float = 10.1,
    temperature_c: float = 2.0,
    strips: int = 0,
) -> dict[str, _F64]: ...
def bench_drive_apply(tau: _ArrayLike) -> _F64: ...

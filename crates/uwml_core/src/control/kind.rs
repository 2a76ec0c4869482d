//! The one table of controller names (docs/api.md): the runtime's configuration `kind`, the
//! Python API's controller names and the labels of the paper's tables all come from here.

use super::AnyParams;

/// Which of the four controllers (docs/control.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ControllerKind {
    /// ASTSMC-ESO, the paper's controller (20)–(22) with the ESO (11).
    AstSmcEso,
    /// SMC-ESO: the same sliding surface with a constant-gain reaching law and the ESO.
    SmcEso,
    /// SMC with a boundary layer (baseline).
    Smc,
    /// Adaptive fuzzy SMC (baseline).
    Afsmc,
}

impl ControllerKind {
    /// Every controller, in the order of the paper's comparison.
    pub const ALL: [ControllerKind; 4] = [
        ControllerKind::AstSmcEso,
        ControllerKind::SmcEso,
        ControllerKind::Smc,
        ControllerKind::Afsmc,
    ];

    /// The configuration name (`kind` of the runtime's `[controller]`): `"astsmc-eso"`,
    /// `"smc-eso"`, `"smc"`, `"afsmc"`.
    pub const fn name(self) -> &'static str {
        match self {
            ControllerKind::AstSmcEso => "astsmc-eso",
            ControllerKind::SmcEso => "smc-eso",
            ControllerKind::Smc => "smc",
            ControllerKind::Afsmc => "afsmc",
        }
    }

    /// The paper's label, also the Python API's controller name: `"ASTSMC-ESO"`, `"SMC-ESO"`,
    /// `"SMC"`, `"AFSMC"`.
    pub const fn label(self) -> &'static str {
        match self {
            ControllerKind::AstSmcEso => "ASTSMC-ESO",
            ControllerKind::SmcEso => "SMC-ESO",
            ControllerKind::Smc => "SMC",
            ControllerKind::Afsmc => "AFSMC",
        }
    }

    /// The controller named `s`: its [`name`](Self::name) or [`label`](Self::label) in any
    /// case, or the legacy spellings without the hyphen (`"ASTSMCESO"`, `"SMCESO"`).
    pub fn from_name(s: &str) -> Option<Self> {
        const LEGACY: [(&str, ControllerKind); 2] = [
            ("astsmceso", ControllerKind::AstSmcEso),
            ("smceso", ControllerKind::SmcEso),
        ];
        ControllerKind::ALL
            .into_iter()
            .find(|k| s.eq_ignore_ascii_case(k.name()))
            .or_else(|| {
                LEGACY
                    .into_iter()
                    .find(|(n, _)| s.eq_ignore_ascii_case(n))
                    .map(|(_, k)| k)
            })
    }
}

impl core::fmt::Display for ControllerKind {
    /// The paper's label.
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.label())
    }
}

impl AnyParams {
    /// Which controller these parameters are for.
    pub fn kind(&self) -> ControllerKind {
        match self {
            AnyParams::AstSmcEso(_) => ControllerKind::AstSmcEso,
            AnyParams::SmcEso(_) => ControllerKind::SmcEso,
            AnyParams::Smc(_) => ControllerKind::Smc,
            AnyParams::Afsmc(_) => ControllerKind::Afsmc,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_labels_round_trip() {
        for k in ControllerKind::ALL {
            assert_eq!(ControllerKind::from_name(k.name()), Some(k));
            assert_eq!(ControllerKind::from_name(k.label()), Some(k));
            // name and label differ only in case
            assert!(k.name().eq_ignore_ascii_case(k.label()));
        }
        assert_eq!(
            ControllerKind::from_name("ASTSMCESO"),
            Some(ControllerKind::AstSmcEso)
        );
        assert_eq!(
            ControllerKind::from_name("Smc-Eso"),
            Some(ControllerKind::SmcEso)
        );
        assert_eq!(ControllerKind::from_name("pid"), None);
        assert_eq!(ControllerKind::from_name("astsmc_eso"), None);
    }
}

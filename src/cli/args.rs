//! The closed sets of the command line, as `clap::ValueEnum`s: `--help` lists their values and a
//! wrong one is a usage error (exit 2) before anything runs. Each maps to the library's own type.

use clap::ValueEnum;
use robot_kin::shaping::{Elbow, Mode, Objective};
use robot_kin::{paper_helix, paper_line, HumanArm, KinError, Path};
use vsm_core::VsmPreset;
use vsrehab::plan::Joint;

/// Waypoints of the helix (the paper does not print its count).
pub const HELIX_POINTS: usize = 100;

/// The name a value has on the command line (and in `--json` output).
pub fn name<T: ValueEnum>(v: &T) -> String {
    v.to_possible_value()
        .map(|p| p.get_name().to_owned())
        .unwrap_or_default()
}

/// A VSM preset of Nelson et al. 2020.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PresetArg {
    /// Fig. 8: c = 10, L_b = 2, φ = π/4, EI = 3.
    Fig8,
    /// Fig. 9: c = 10, L_b = 4, φ = π/4, EI = 3.
    Fig9,
}

impl PresetArg {
    /// The library's preset.
    pub fn preset(self) -> VsmPreset {
        match self {
            PresetArg::Fig8 => VsmPreset::fig8(),
            PresetArg::Fig9 => VsmPreset::fig9(),
        }
    }
}

/// A task path.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PathArg {
    /// The paper's straight line (0.2, 0.2, 0.2) → (0.7, 0.7, 0.7), 11 waypoints.
    Line,
    /// This project's helix (the paper gives no parameters), 100 waypoints.
    Helix,
}

impl PathArg {
    /// The path's waypoints and tangents.
    ///
    /// # Errors
    /// None for the built-in paths (the helix's parameters are fixed and valid).
    pub fn path(self) -> Result<Path, KinError> {
        match self {
            PathArg::Line => Ok(paper_line()),
            PathArg::Helix => paper_helix(HELIX_POINTS),
        }
    }
}

/// What the compliances are shaped for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ObjectiveArg {
    /// Maximise λmin/λmax of the compliance (Figs. 15, 18; certified).
    Isotropy,
    /// The paper's alignment of the compliance with the tangent (Fig. 14; local).
    Alignment,
    /// Stiff along the tangent, the equilibrium leading the hand (§5).
    Assistive,
    /// Stiff along the tangent, the equilibrium lagging the hand (§5).
    Resistive,
    /// Stiff across the tangent, compliant along it (§5).
    Corrective,
    /// As compliant as the bounds allow (§5).
    Passive,
}

impl ObjectiveArg {
    /// The library's objective.
    pub fn objective(self) -> Objective {
        match self {
            ObjectiveArg::Isotropy => Objective::Isotropy,
            ObjectiveArg::Alignment => Objective::Alignment,
            ObjectiveArg::Assistive => Objective::Mode(Mode::Assistive),
            ObjectiveArg::Resistive => Objective::Mode(Mode::Resistive),
            ObjectiveArg::Corrective => Objective::Mode(Mode::Corrective),
            ObjectiveArg::Passive => Objective::Mode(Mode::Passive),
        }
    }
}

/// How the elbow is placed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ElbowArg {
    /// In the plane z = 0 (closed form, Fig. 12).
    Z0,
    /// The Jacobian pseudoinverse path (eq. 4, Fig. 13).
    Pinv,
    /// The elbow angle ψ optimised with the compliances (the robot's redundancy).
    Free,
}

impl ElbowArg {
    /// The library's elbow placement.
    pub fn elbow(self) -> Elbow {
        match self {
            ElbowArg::Z0 => Elbow::Z0,
            ElbowArg::Pinv => Elbow::Pinv,
            ElbowArg::Free => Elbow::Free,
        }
    }
}

/// How each actuator's joint spring is built.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum JointArg {
    /// Two mechanisms in opposition (odd torque, τ(0) = 0).
    Antagonistic,
    /// One idler span (one-sided, preloaded; a linearisation).
    OneSided,
}

impl JointArg {
    /// The library's joint.
    pub fn joint(self) -> Joint {
        match self {
            JointArg::Antagonistic => Joint::Antagonistic,
            JointArg::OneSided => Joint::OneSided,
        }
    }
}

/// The patient's arm the plan keeps clear of.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ArmArg {
    /// The synthetic stand-in of the Fig. 16 check.
    Synthetic,
    /// No arm (no interference check).
    None,
}

impl ArmArg {
    /// The library's arm, if any.
    pub fn arm(self) -> Option<HumanArm> {
        match self {
            ArmArg::Synthetic => Some(HumanArm::synthetic()),
            ArmArg::None => None,
        }
    }
}

/// Where a CSV goes: `-` is standard output, anything else a file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Output {
    /// Standard output.
    Stdout,
    /// A file (created or truncated).
    File(std::path::PathBuf),
}

impl std::str::FromStr for Output {
    type Err = std::convert::Infallible;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(if s == "-" {
            Output::Stdout
        } else {
            Output::File(s.into())
        })
    }
}

//! The mirror symmetry of the "grid" stage family: the stage is symmetric about the planes x = 0
//! and y = 0, so every mode is even or odd about each of them.

use serde::{Deserialize, Serialize};

/// Symmetry class of a mode of a stage symmetric about x = 0 and y = 0. The first letter is the
/// symmetry about the plane x = 0, the second about y = 0: S when the vertical displacement w is
/// even about that plane (w(-x, y) = w(x, y)), A when it is odd.
///
/// The rigid modes fall into: z translation SS, rotation theta_x (w = y) SA, theta_y (w = -x) AS.
/// With a four-point layout symmetric about both planes, a mode couples only into the channel of
/// its own class (and an AA mode into none).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum SymmetryClass {
    SS,
    SA,
    AS,
    AA,
}

impl SymmetryClass {
    pub const ALL: [SymmetryClass; 4] = [Self::SS, Self::SA, Self::AS, Self::AA];

    /// Is w odd about the plane x = 0?
    pub fn odd_in_x(self) -> bool {
        matches!(self, Self::AS | Self::AA)
    }

    /// Is w odd about the plane y = 0?
    pub fn odd_in_y(self) -> bool {
        matches!(self, Self::SA | Self::AA)
    }

    /// The class of a field with the given parities.
    pub fn from_parity(odd_in_x: bool, odd_in_y: bool) -> Self {
        match (odd_in_x, odd_in_y) {
            (false, false) => Self::SS,
            (false, true) => Self::SA,
            (true, false) => Self::AS,
            (true, true) => Self::AA,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::SS => "SS",
            Self::SA => "SA",
            Self::AS => "AS",
            Self::AA => "AA",
        }
    }
}

impl std::fmt::Display for SymmetryClass {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

//! Smoothing: path pieces, the Case-1 and CSC primitives, Algorithm 2 (DESIGN.md sections 5
//! and 6), clothoids and the continuous-curvature smoothing (section 12).

mod algorithm2;
mod cc;
mod clothoid;
mod piece;
pub(crate) mod primitives;

pub use algorithm2::{formation_radius_floor, smooth_waypoints, SmoothOptions, SmoothStats};
pub use cc::{cc_case1, cc_csc, cc_turn, smooth_waypoints_cc, CcCsc, CcTurn};
pub use clothoid::{fresnel_cs, Clothoid};
pub(crate) use clothoid::{GL_NODES, GL_WEIGHTS};
pub use piece::{Arc, Line, Piece, Pose};
pub use primitives::{
    case1, case1_shortest, csc, csc_lengths, csc_shortest, Case1Path, CscPath, CscWord, Turn,
};

//! Smoothing: path pieces, the Case-1 and CSC primitives, and Algorithm 2 (DESIGN.md sections 5
//! and 6).

mod algorithm2;
mod piece;
pub(crate) mod primitives;

pub use algorithm2::{formation_radius_floor, smooth_waypoints, SmoothOptions, SmoothStats};
pub use piece::{Arc, Line, Piece, Pose};
pub use primitives::{
    case1, case1_shortest, csc, csc_lengths, csc_shortest, Case1Path, CscPath, CscWord, Turn,
};

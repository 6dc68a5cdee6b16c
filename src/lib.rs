//! The `formation` facade: re-exports [`formation_core`].
pub use formation_core::*;

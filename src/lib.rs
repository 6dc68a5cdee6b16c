//! The `formation` facade: re-exports [`formation_core`].
pub use formation_core::*;

/// The README, so that its Rust snippets compile and run as doctests of this crate.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeSnippets;

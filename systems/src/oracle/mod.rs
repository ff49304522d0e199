//! The oracle's hints: the goal distance after every possible move and pair of moves. They combine
//! navigation's goal fields with locomotion's moves, so this module sits above both.

mod plugin;

pub use plugin::{OracleHintsWanted, OraclePlugin, OracleSystems, compute_oracle_hints};

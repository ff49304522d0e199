//! vxn-fuzz: a seeded, mutation-based fuzzer of the readers of outside data (scenario TOML,
//! Habitat episode files, WAV, SOFA, glTF scenes, checkpoints with their JSON configs, optimizer states).
//!
//! Each target writes mutated bytes into files and calls the engine's real reader on their
//! paths; the reader must return `Ok` or an error whose message names the file, and must never
//! panic, hang or allocate beyond a worker's memory limit. Everything random comes from the
//! seed, so a run is reproducible. `vxn-fuzz run TARGET --seconds N` fuzzes one target,
//! `vxn-fuzz all --seconds N` every one (the benchmark command), `vxn-fuzz replay TARGET DIR`
//! reruns a saved finding and `vxn-fuzz seed-corpus` rewrites the generated seeds.

pub mod mutation;
pub mod seeds;
pub mod single_buffer;
pub mod supervisor;
pub mod targets;
#[cfg(test)]
mod tests;
pub mod worker;

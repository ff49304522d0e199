//! One input as one byte string, for coverage-guided fuzzers (libFuzzer through cargo-fuzz in
//! `fuzz/coverage/`), which mutate a single buffer.
//!
//! The layout: the variant as one byte when the target has several, then every file but the
//! last behind its length (`u32`, little-endian), then the last file. Decoding is total, so that
//! every buffer a fuzzer makes is an input: a missing variant byte is variant 0, a variant
//! byte past the last variant wraps, and a length past the end (or one cut short) takes what
//! is left.

use std::path::Path;

use anyhow::Context;

use crate::targets::{Input, Target};
use crate::worker::{names_its_file, read_recording_panics};

/// The bytes of a length prefix.
const LENGTH_BYTES: usize = 4;

/// `input` as one buffer that [`decode`] turns back into it.
pub fn encode(target: &dyn Target, input: &Input) -> Vec<u8> {
    let mut bytes = Vec::new();
    if target.variants() > 1 {
        bytes.push(u8::try_from(input.variant).expect("targets have fewer than 256 variants"));
    }
    if let Some((last, leading)) = input.parts.split_last() {
        for part in leading {
            let length = u32::try_from(part.len()).expect("seed files are under 4 GiB");
            bytes.extend_from_slice(&length.to_le_bytes());
            bytes.extend_from_slice(part);
        }
        bytes.extend_from_slice(last);
    }
    bytes
}

/// The input a buffer holds, for any buffer (see the module documentation).
pub fn decode(target: &dyn Target, mut bytes: &[u8]) -> Input {
    let mut variant = 0;
    if target.variants() > 1
        && let Some((&first, rest)) = bytes.split_first()
    {
        variant = usize::from(first) % target.variants();
        bytes = rest;
    }
    let files = target.files().len();
    let mut parts = Vec::with_capacity(files);
    for _ in 1..files {
        let (length, rest) = match bytes.split_first_chunk::<LENGTH_BYTES>() {
            Some((length, rest)) => (u32::from_le_bytes(*length) as usize, rest),
            None => (bytes.len(), &[][..]),
        };
        let (part, rest) = rest.split_at(length.min(rest.len()));
        parts.push(part.to_vec());
        bytes = rest;
    }
    parts.push(bytes.to_vec());
    Input { parts, variant }
}

/// Runs the target's reader on the input in `bytes`, its files written into `work`, and
/// panics, which a coverage-guided fuzzer records as a crash, at a finding: a panic that
/// escaped the reader, or an error that does not name the file. Panics the reader catches
/// itself are none (see [`read_recording_panics`]).
pub fn check(target: &dyn Target, bytes: &[u8], work: &Path) {
    let input = decode(target, bytes);
    target
        .write(&input, work)
        .unwrap_or_else(|error| panic!("writing the input into {}: {error}", work.display()));
    match read_recording_panics(target, &input, work) {
        Ok(Ok(())) => {}
        Ok(Err(message)) => assert!(
            names_its_file(&message, work),
            "the {} reader's error does not name the file: {message}",
            target.name()
        ),
        Err(panic) => panic!("the {} reader panicked: {panic}", target.name()),
    }
}

/// Writes each seed of `target` from its corpus directory `corpus` into `output` as one
/// encoded file, `seed-{index}`, and returns how many it wrote.
pub fn write_encoded_seeds(
    target: &dyn Target,
    corpus: &Path,
    output: &Path,
) -> anyhow::Result<usize> {
    let seeds = target.seeds(corpus)?;
    std::fs::create_dir_all(output)
        .with_context(|| format!("creating the directory {}", output.display()))?;
    for (index, seed) in seeds.iter().enumerate() {
        let path = output.join(format!("seed-{index}"));
        std::fs::write(&path, encode(target, seed))
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(seeds.len())
}

//! The harness tested on itself: every target survives a short seeded run on its corpus, and
//! the worker catches and saves what it should.

use std::path::Path;

use crate::single_buffer;
use crate::targets::{Input, InputFile, TARGET_NAMES, Target, target};
use crate::worker::{
    Budget, FindingKind, WorkerOptions, load_finding, normalise_message, run_worker,
};

/// Runs `target` for `executions` seeded executions in this process and returns the summary.
fn short_run(
    target: &dyn Target,
    executions: u64,
    findings: &Path,
) -> crate::worker::WorkerSummary {
    let work = tempfile::tempdir().unwrap();
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("corpus")
        .join(target.name());
    let options = WorkerOptions {
        seed: 17,
        budget: Budget::Executions(executions),
        work: &work.path().join("work"),
        findings,
        corpus: &corpus,
    };
    let mut reports: Vec<u8> = Vec::new();
    run_worker(target, &options, &mut reports).unwrap()
}

/// Executions per target in the test: a few hundred, fewer for the SOFA seed (sofar's parser
/// is slow in the dev profile), so that the whole test stays within seconds.
fn executions_in_test(name: &str) -> u64 {
    match name {
        "sofa" => 40,
        "episodes" => 150,
        _ => 300,
    }
}

#[test]
fn every_target_accepts_its_seeds_and_survives_a_short_seeded_run() {
    for name in TARGET_NAMES {
        let target = target(name).unwrap();
        let findings = tempfile::tempdir().unwrap();
        let summary = short_run(target.as_ref(), executions_in_test(name), findings.path());
        assert!(
            summary.rejected_seeds.is_empty(),
            "{name}: {:?}",
            summary.rejected_seeds
        );
        assert_eq!(summary.executions, executions_in_test(name));
        // Slow executions are left out: on a loaded machine, in the dev profile, a reader may
        // take seconds without being at fault.
        assert!(
            summary
                .findings
                .iter()
                .all(|(kind, count)| *kind == FindingKind::Slow || *count == 0),
            "{name}: {:?} (saved in {})",
            summary.findings,
            findings.keep().display()
        );
        // The mutants reached the readers' checks: several kinds of error, every one naming
        // the file (an unnamed error would be a finding). In the dev profile sofar's parser
        // (winnow) turns malformed input into debug-assertion panics, which `MeasuredHead::open`
        // reports as one kind of error, so the SOFA target shows a single kind there.
        let kinds = if name == "sofa" && cfg!(debug_assertions) {
            1
        } else {
            3
        };
        assert!(
            summary.messages.len() >= kinds,
            "{name}: {:?}",
            summary.messages
        );
        assert!(summary.accepted >= 1, "{name}");
    }
}

/// A reader that panics on inputs holding `boom`, fails without naming the file on inputs
/// holding `quiet`, and otherwise fails naming it.
struct FaultyReader;

impl Target for FaultyReader {
    fn name(&self) -> &'static str {
        "faulty"
    }

    fn files(&self) -> &'static [InputFile] {
        &[InputFile {
            name: "input.txt",
            text: true,
        }]
    }

    fn seeds(&self, _corpus: &Path) -> anyhow::Result<Vec<Input>> {
        Ok(["boom", "quiet", "fine"]
            .map(|text| Input {
                parts: vec![text.as_bytes().to_vec()],
                variant: 0,
            })
            .to_vec())
    }

    fn read(&self, _input: &Input, work: &Path) -> Result<(), String> {
        let path = work.join("input.txt");
        let text = std::fs::read(&path).unwrap();
        let contains = |word: &[u8]| text.windows(word.len()).any(|window| window == word);
        if contains(b"boom") {
            panic!("the reader blew up");
        }
        if contains(b"quiet") {
            return Err("something is wrong somewhere".into());
        }
        Err(format!("{}: not what was expected", path.display()))
    }
}

#[test]
fn panics_and_errors_that_do_not_name_the_file_are_saved_as_findings() {
    let findings = tempfile::tempdir().unwrap();
    let summary = short_run(&FaultyReader, 50, findings.path());
    let count = |kind: FindingKind| summary.findings[kind as usize].1;
    assert!(count(FindingKind::Panic) >= 1, "{:?}", summary.findings);
    assert!(count(FindingKind::Unnamed) >= 1, "{:?}", summary.findings);
    assert_eq!(count(FindingKind::Crash) + count(FindingKind::Hang), 0);
    let mut saved: Vec<_> = std::fs::read_dir(findings.path())
        .unwrap()
        .map(|entry| entry.unwrap().path())
        .collect();
    saved.sort();
    // One directory per kind and place: the panic's place, and the unnamed error's message.
    assert_eq!(saved.len(), 2, "{saved:?}");
    let panic = saved
        .iter()
        .find(|path| {
            path.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("panic-")
        })
        .unwrap();
    let note = std::fs::read_to_string(panic.join("finding.txt")).unwrap();
    assert!(
        note.contains("the reader blew up") && note.contains("tests.rs:"),
        "{note}"
    );
    let input = load_finding(&FaultyReader, panic).unwrap();
    assert!(String::from_utf8_lossy(&input.parts[0]).contains("boom"));
}

#[test]
fn messages_are_normalised_to_their_kind() {
    let work = Path::new("/tmp/work-7");
    assert_eq!(
        normalise_message(
            "/tmp/work-7/scenario.toml: line 12, column 3: unknown field `foo`, expected \"bar\"",
            work
        ),
        "<file>/scenario.toml: line N, column N: unknown field `…`, expected \"…\""
    );
}

#[test]
fn every_seed_survives_the_single_buffer_encoding_and_any_buffer_decodes() {
    for name in TARGET_NAMES {
        let target = target(name).unwrap();
        let corpus = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("corpus")
            .join(name);
        let seeds = target.seeds(&corpus).unwrap();
        for seed in &seeds {
            let encoded = single_buffer::encode(target.as_ref(), seed);
            assert_eq!(
                &single_buffer::decode(target.as_ref(), &encoded),
                seed,
                "{name}"
            );
        }
        // Whatever a fuzzer makes is an input with every file and a valid variant, cut short
        // or not.
        let longest = single_buffer::encode(target.as_ref(), seeds.last().unwrap());
        for length in [0, 1, 3, 5, 9, longest.len() / 2] {
            let input = single_buffer::decode(target.as_ref(), &longest[..length]);
            assert_eq!(input.parts.len(), target.files().len(), "{name}");
            assert!(input.variant < target.variants(), "{name}");
            let total: usize = input.parts.iter().map(Vec::len).sum();
            assert!(total <= length, "{name}");
        }
    }
}

#[test]
fn a_length_prefix_past_the_end_gives_the_rest_and_a_variant_byte_wraps() {
    let two_files = target("glb").unwrap();
    let mut bytes = u32::MAX.to_le_bytes().to_vec();
    bytes.extend_from_slice(b"glTF");
    let input = single_buffer::decode(two_files.as_ref(), &bytes);
    assert_eq!(input.parts, vec![b"glTF".to_vec(), Vec::new()]);

    let episodes = target("episodes").unwrap();
    let input = single_buffer::decode(episodes.as_ref(), &[8 + 3, b'{']);
    assert_eq!((input.variant, input.parts), (3, vec![b"{".to_vec()]));
}

#[test]
fn the_single_buffer_check_panics_only_at_findings() {
    let work = tempfile::tempdir().unwrap();
    single_buffer::check(&FaultyReader, b"fine", work.path());
    for (bytes, expected) in [
        (&b"boom"[..], "the reader blew up"),
        (b"quiet", "does not name the file"),
    ] {
        let panic = std::panic::catch_unwind(|| {
            single_buffer::check(&FaultyReader, bytes, work.path());
        })
        .unwrap_err();
        let message = panic
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| panic.downcast_ref::<&str>().map(|text| (*text).to_owned()))
            .unwrap();
        assert!(message.contains(expected), "{message}");
    }
}

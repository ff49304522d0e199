//! The supervisor: runs a target's worker in a child process under a memory limit, restarts it
//! after a crash or a hang, saves the input a crashed worker was reading, and sums up what its
//! workers did.

use std::collections::BTreeSet;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::Context;

use crate::targets::target;
use crate::worker::{FindingKind, HANG_AFTER, HANG_EXIT_CODE, load_finding, save_finding};

/// Where a fuzzing run finds its seeds, works and keeps its findings, and its limits.
#[derive(Clone, Debug)]
pub struct RunSettings {
    pub seconds: u64,
    pub seed: u64,
    /// The seed corpus root; target `t`'s seeds are in `corpus/t`.
    pub corpus: PathBuf,
    /// Findings of target `t` go to `findings/t`.
    pub findings: PathBuf,
    /// Work directories are made under this one.
    pub work: PathBuf,
    /// The address-space limit of a worker, mebibytes.
    pub memory_mebibytes: u64,
}

/// What fuzzing one target found.
#[derive(Clone, Debug, Default)]
pub struct TargetReport {
    pub target: String,
    pub seconds: f64,
    pub executions: u64,
    pub accepted: u64,
    /// Findings by kind, in [`FindingKind::ALL`] order.
    pub findings: Vec<(FindingKind, u64)>,
    /// The directories findings were saved in.
    pub finding_directories: Vec<PathBuf>,
    /// The distinct normalised error messages.
    pub messages: BTreeSet<String>,
    /// Seeds the reader rejected: the corpus needs fixing.
    pub rejected_seeds: Vec<String>,
    /// Workers started (1 plus one per crash or hang).
    pub workers: u64,
}

impl TargetReport {
    pub fn executions_per_second(&self) -> f64 {
        self.executions as f64 / self.seconds.max(1e-9)
    }

    pub fn finding_count(&self) -> u64 {
        self.findings.iter().map(|(_, count)| count).sum()
    }
}

/// A worker that says nothing for this long is stuck beyond its own watchdog and is killed.
const SILENCE_LIMIT: Duration = Duration::from_secs(3 * HANG_AFTER.as_secs());

/// How much of a worker's standard error a crash finding keeps.
const STDERR_TAIL_BYTES: usize = 4096;

/// Fuzzes `target_name` for `settings.seconds`, in workers spawned from this executable.
pub fn supervise(target_name: &str, settings: &RunSettings) -> anyhow::Result<TargetReport> {
    // Building the target here checks its name and corpus before any worker starts.
    let target = target(target_name)?;
    let findings = settings.findings.join(target_name);
    let work = settings
        .work
        .join(format!("{target_name}-{}", std::process::id()));
    let mut report = TargetReport {
        target: target_name.to_owned(),
        findings: FindingKind::ALL.into_iter().map(|kind| (kind, 0)).collect(),
        ..TargetReport::default()
    };
    let started = Instant::now();
    let deadline = started + Duration::from_secs(settings.seconds);
    while Instant::now() < deadline {
        let remaining = deadline.saturating_duration_since(Instant::now());
        let seed = settings
            .seed
            .wrapping_add(report.workers.wrapping_mul(0x9e37_79b9_7f4a_7c15));
        report.workers += 1;
        let mut child = Command::new(std::env::current_exe()?)
            .arg("worker")
            .arg(target_name)
            .args(["--seed", &seed.to_string()])
            .args(["--seconds", &remaining.as_secs_f64().to_string()])
            .arg("--work")
            .arg(&work)
            .arg("--findings")
            .arg(&findings)
            .arg("--corpus")
            .arg(settings.corpus.join(target_name))
            .args(["--memory-mebibytes", &settings.memory_mebibytes.to_string()])
            .env("RAYON_NUM_THREADS", "1")
            // The end of a crashed worker's standard error is its message, not a backtrace.
            .env("RUST_BACKTRACE", "0")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .context("starting a fuzz worker")?;
        let lines = forward_lines(child.stdout.take().expect("piped"));
        let stderr = keep_tail(child.stderr.take().expect("piped"));

        let mut run = WorkerRun::default();
        let mut last_heard = Instant::now();
        let status = loop {
            match lines.recv_timeout(Duration::from_secs(1)) {
                Ok(line) => {
                    last_heard = Instant::now();
                    run.take(&line, &mut report);
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => break child.wait()?,
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if last_heard.elapsed() > SILENCE_LIMIT {
                        // A kill that fails means the child has exited already; wait says how.
                        let _ = child.kill();
                        let status = child.wait()?;
                        run.silent = true;
                        break status;
                    }
                }
            }
        };
        let stderr_tail = stderr.join().unwrap_or_default();
        report.executions += run.executions;
        report.accepted += run.accepted;
        for (kind, count) in &mut report.findings {
            *count += run.final_counts.as_ref().map_or_else(
                || {
                    run.reported
                        .iter()
                        .filter(|reported| *reported == kind)
                        .count() as u64
                },
                |counts| counts[*kind as usize],
            );
        }
        if status.success() {
            continue;
        }
        if status.code() == Some(HANG_EXIT_CODE) {
            // The worker saved the hang itself.
            continue;
        }
        anyhow::ensure!(
            run.started,
            "the {target_name} worker stopped ({status}) before its first execution; the end of \
             its standard error:\n{stderr_tail}"
        );
        let kind = if run.silent {
            FindingKind::Hang
        } else {
            FindingKind::Crash
        };
        report.findings[kind as usize].1 += 1;
        let input = load_finding(target.as_ref(), &work)?;
        let note = format!(
            "the worker {status} after {} executions{}; the end of its standard error:\n{}",
            run.executions,
            if run.silent {
                " and a silence of more than 30 s"
            } else {
                ""
            },
            stderr_tail
        );
        let directory = save_finding(target.as_ref(), &input, &findings, kind, &note)?;
        report.finding_directories.push(directory);
    }
    report.seconds = started.elapsed().as_secs_f64();
    std::fs::create_dir_all(&findings)?;
    let messages: Vec<&str> = report.messages.iter().map(String::as_str).collect();
    std::fs::write(findings.join("messages.txt"), messages.join("\n") + "\n")
        .with_context(|| format!("writing the messages into {}", findings.display()))?;
    if work.exists() {
        std::fs::remove_dir_all(&work)
            .with_context(|| format!("removing the work directory {}", work.display()))?;
    }
    Ok(report)
}

/// What the supervisor heard from one worker.
#[derive(Default)]
struct WorkerRun {
    executions: u64,
    accepted: u64,
    /// The kinds of the findings the worker saved and reported one by one.
    reported: Vec<FindingKind>,
    /// The worker's own count of every finding, given when it ends normally.
    final_counts: Option<Vec<u64>>,
    /// Whether the worker was killed for saying nothing.
    silent: bool,
    /// Whether the worker got as far as its first execution.
    started: bool,
}

impl WorkerRun {
    /// Takes one line of the worker's protocol (see [`crate::worker::Reports`]).
    fn take(&mut self, line: &str, report: &mut TargetReport) {
        let (word, rest) = line.split_once(' ').unwrap_or((line, ""));
        match word {
            "started" => self.started = true,
            "executions" => self.executions = rest.parse().unwrap_or(self.executions),
            "accepted" => self.accepted = rest.parse().unwrap_or(self.accepted),
            "message" => {
                report.messages.insert(rest.to_owned());
            }
            "rejected-seed" => report.rejected_seeds.push(rest.to_owned()),
            "finding" => {
                let (kind, directory) = rest.split_once(' ').unwrap_or((rest, ""));
                if let Some(kind) = FindingKind::from_name(kind) {
                    self.reported.push(kind);
                }
                report.finding_directories.push(PathBuf::from(directory));
            }
            "counts" => {
                self.final_counts = Some(
                    rest.split(' ')
                        .filter_map(|count| count.parse().ok())
                        .collect(),
                );
            }
            _ => {}
        }
    }
}

/// Sends every line `stream` gives to the returned channel, from a thread.
fn forward_lines(stream: impl Read + Send + 'static) -> mpsc::Receiver<String> {
    let (sender, receiver) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stream).lines() {
            let Ok(line) = line else { break };
            if sender.send(line).is_err() {
                break;
            }
        }
    });
    receiver
}

/// Reads `stream` to its end from a thread, keeping its last [`STDERR_TAIL_BYTES`].
fn keep_tail(mut stream: impl Read + Send + 'static) -> std::thread::JoinHandle<String> {
    std::thread::spawn(move || {
        let mut tail: Vec<u8> = Vec::new();
        let mut buffer = [0u8; 4096];
        while let Ok(read) = stream.read(&mut buffer) {
            if read == 0 {
                break;
            }
            tail.extend_from_slice(&buffer[..read]);
            if tail.len() > 2 * STDERR_TAIL_BYTES {
                tail.drain(..tail.len() - STDERR_TAIL_BYTES);
            }
        }
        let start = tail.len().saturating_sub(STDERR_TAIL_BYTES);
        String::from_utf8_lossy(&tail[start..]).into_owned()
    })
}

/// Limits this process's address space to `mebibytes`, so that an allocation beyond it fails
/// (and aborts the worker) instead of taking the machine's memory.
pub fn limit_memory(mebibytes: u64) -> anyhow::Result<()> {
    let bytes = mebibytes.saturating_mul(1 << 20) as libc::rlim_t;
    let limit = libc::rlimit {
        rlim_cur: bytes,
        rlim_max: bytes,
    };
    // SAFETY: setrlimit reads the struct it is given and changes only this process's limits.
    let result = unsafe { libc::setrlimit(libc::RLIMIT_AS, &limit) };
    anyhow::ensure!(
        result == 0,
        "cannot limit the worker's memory to {mebibytes} MiB: {}",
        std::io::Error::last_os_error()
    );
    Ok(())
}

/// The table `run` and `all` print: one row per target.
pub fn report_table(reports: &[TargetReport]) -> String {
    let mut table = format!(
        "{:<16} {:>8} {:>11} {:>9} {:>9} {:>6} {:>7} {:>5} {:>5} {:>6} {:>9}\n",
        "target",
        "seconds",
        "executions",
        "exec/s",
        "accepted",
        "panic",
        "unnamed",
        "slow",
        "hang",
        "crash",
        "messages"
    );
    for report in reports {
        let count = |kind: FindingKind| report.findings[kind as usize].1;
        table.push_str(&format!(
            "{:<16} {:>8.0} {:>11} {:>9.1} {:>9} {:>6} {:>7} {:>5} {:>5} {:>6} {:>9}\n",
            report.target,
            report.seconds,
            report.executions,
            report.executions_per_second(),
            report.accepted,
            count(FindingKind::Panic),
            count(FindingKind::Unnamed),
            count(FindingKind::Slow),
            count(FindingKind::Hang),
            count(FindingKind::Crash),
            report.messages.len()
        ));
    }
    table
}

/// The details below the table: where findings were saved and seeds that were rejected.
pub fn report_details(reports: &[TargetReport]) -> String {
    let mut details = String::new();
    for report in reports {
        for directory in &report.finding_directories {
            details.push_str(&format!(
                "{}: finding in {}\n",
                report.target,
                directory.display()
            ));
        }
        for message in &report.rejected_seeds {
            details.push_str(&format!(
                "{}: a seed was rejected: {message}\n",
                report.target
            ));
        }
    }
    details
}

/// The default corpus, findings and work directories: `fuzz/corpus`, `fuzz/findings` and one
/// under the system's temporary directory.
pub fn default_directories() -> (PathBuf, PathBuf, PathBuf) {
    let crate_root = Path::new(env!("CARGO_MANIFEST_DIR"));
    (
        crate_root.join("corpus"),
        crate_root.join("findings"),
        std::env::temp_dir().join("vxn-fuzz-work"),
    )
}

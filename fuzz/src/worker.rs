//! The worker: mutates inputs, writes them into its work directory and calls the target's
//! reader on them, one execution after another, catching panics and timing every execution.
//! It runs in a child process (see [`crate::supervisor`]) so that an abort, a stack overflow or
//! an allocation beyond the memory limit ends only the worker, leaving the input it was reading
//! in the work directory.
//!
//! There is no coverage instrumentation (an instrumented build of candle, wgpu and bevy would
//! cost far more than it finds here). As a cheap stand-in for coverage guidance, a mutant that
//! makes an error message of a kind not seen before (numbers, quoted names and the work
//! directory blanked out) joins the in-memory corpus, so later mutations start from inputs that
//! got past different checks.

use std::collections::BTreeSet;
use std::io::Write;
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, Once};
use std::time::{Duration, Instant};

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

use crate::mutation::Mutator;
use crate::targets::{Input, Target};

/// An execution running longer than this is a hang: the worker saves its input and exits.
pub const HANG_AFTER: Duration = Duration::from_secs(10);

/// An execution that returns after longer than this is slow: its input is saved (a reader of
/// files of a few kilobytes, or the 1 MB SOFA seed, should take milliseconds).
pub const SLOW_AFTER: Duration = Duration::from_secs(2);

/// The exit code of a worker that stopped on a hang it saved itself.
pub const HANG_EXIT_CODE: i32 = 3;

/// The most inputs the in-memory corpus holds beside the seeds.
const CORPUS_CAPACITY: usize = 512;

/// What went wrong with one input.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum FindingKind {
    /// The reader panicked.
    Panic,
    /// The reader returned an error that does not name the file.
    Unnamed,
    /// The reader took longer than [`SLOW_AFTER`] but returned.
    Slow,
    /// The reader ran past [`HANG_AFTER`] and the worker stopped it.
    Hang,
    /// The worker process died (abort, signal, allocation beyond the memory limit).
    Crash,
}

impl FindingKind {
    pub const ALL: [FindingKind; 5] = [
        FindingKind::Panic,
        FindingKind::Unnamed,
        FindingKind::Slow,
        FindingKind::Hang,
        FindingKind::Crash,
    ];

    pub fn name(self) -> &'static str {
        match self {
            FindingKind::Panic => "panic",
            FindingKind::Unnamed => "unnamed-error",
            FindingKind::Slow => "slow",
            FindingKind::Hang => "hang",
            FindingKind::Crash => "crash",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|kind| kind.name() == name)
    }
}

/// When the worker stops.
#[derive(Clone, Copy, Debug)]
pub enum Budget {
    /// After this much time.
    Time(Duration),
    /// After this many executions.
    Executions(u64),
}

/// What a worker is asked to do.
pub struct WorkerOptions<'a> {
    pub seed: u64,
    pub budget: Budget,
    /// Where the current input's files are written (emptied first).
    pub work: &'a Path,
    /// Where findings are saved, one directory each.
    pub findings: &'a Path,
    /// The target's seed corpus directory.
    pub corpus: &'a Path,
}

/// What a worker did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WorkerSummary {
    pub executions: u64,
    /// Inputs the reader accepted.
    pub accepted: u64,
    /// Findings by kind, in [`FindingKind::ALL`] order.
    pub findings: Vec<(FindingKind, u64)>,
    /// The normalised error messages seen.
    pub messages: BTreeSet<String>,
    /// Seeds the reader rejected, with its message: the corpus is wrong.
    pub rejected_seeds: Vec<String>,
}

/// Where the worker tells the supervisor what happens, one line each: `started` (before the
/// first execution), `executions N`, `accepted N`, `message TEXT`, `rejected-seed TEXT`,
/// `finding KIND DIRECTORY` and, at the end, `counts` with the findings of each kind.
pub trait Reports {
    fn line(&mut self, line: &str);
}

impl<W: Write> Reports for W {
    fn line(&mut self, line: &str) {
        // A supervisor that stopped listening is gone; the worker's own summary still counts.
        let _ = writeln!(self, "{line}").and_then(|()| self.flush());
    }
}

/// The panic of the execution in progress: its message and place, recorded by the hook that
/// [`run_worker`] installs instead of printing it.
static LAST_PANIC: Mutex<Option<String>> = Mutex::new(None);

/// Whether an execution is in progress, when panics are recorded rather than printed. It is
/// global, not per thread, because readers panic on rayon's threads too.
static IN_EXECUTION: AtomicBool = AtomicBool::new(false);

/// Installs, once, a panic hook that records panics during executions in [`LAST_PANIC`] and
/// leaves every other panic to the hook that was there before.
fn install_quiet_panic_hook() {
    static INSTALLED: Once = Once::new();
    INSTALLED.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !IN_EXECUTION.load(Ordering::SeqCst) {
                previous(info);
                return;
            }
            let payload = info.payload();
            let message = payload
                .downcast_ref::<&str>()
                .map(|text| (*text).to_owned())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic without a message".to_owned());
            let place = info
                .location()
                .map(|location| format!("{}:{}", location.file(), location.line()))
                .unwrap_or_else(|| "an unknown place".to_owned());
            *LAST_PANIC
                .lock()
                .unwrap_or_else(|poison| poison.into_inner()) =
                Some(format!("{message} (at {place})"));
        }));
    });
}

/// Calls the target's reader on `input`'s files in `work` with panics recorded, not printed:
/// the reader's own outcome, or the message and place of a panic that escaped it. A panic the
/// reader catches itself (as the glTF loader does with the gltf crate's) is no finding.
pub fn read_recording_panics(
    target: &dyn Target,
    input: &Input,
    work: &Path,
) -> Result<Result<(), String>, String> {
    install_quiet_panic_hook();
    IN_EXECUTION.store(true, Ordering::SeqCst);
    let outcome = std::panic::catch_unwind(AssertUnwindSafe(|| target.read(input, work)));
    IN_EXECUTION.store(false, Ordering::SeqCst);
    outcome.map_err(|_| {
        LAST_PANIC
            .lock()
            .unwrap_or_else(|poison| poison.into_inner())
            .take()
            .unwrap_or_else(|| "a panic the hook did not see".to_owned())
    })
}

/// What the watchdog thread watches: milliseconds since the worker started at which the current
/// execution began, 0 between executions. `stopped` ends its thread when the worker is done.
struct Watchdog {
    origin: Instant,
    execution_started: AtomicU64,
    stopped: AtomicBool,
}

impl Watchdog {
    fn elapsed_milliseconds(&self) -> u64 {
        // At least 1, so that 0 keeps meaning "between executions".
        (self.origin.elapsed().as_millis() as u64).max(1)
    }

    fn begin(&self) {
        self.execution_started
            .store(self.elapsed_milliseconds(), Ordering::SeqCst);
    }

    fn end(&self) {
        self.execution_started.store(0, Ordering::SeqCst);
    }

    /// How long the current execution has run, if one is running.
    fn running_for(&self) -> Option<Duration> {
        let started = self.execution_started.load(Ordering::SeqCst);
        (started != 0)
            .then(|| Duration::from_millis(self.elapsed_milliseconds().saturating_sub(started)))
    }
}

/// Copies `input`'s files and a note saying what happened into a new directory under
/// `findings`, named after the kind and a hash of the input; returns the directory.
pub fn save_finding(
    target: &dyn Target,
    input: &Input,
    findings: &Path,
    kind: FindingKind,
    note: &str,
) -> std::io::Result<PathBuf> {
    let hash = input
        .parts
        .iter()
        .flatten()
        .fold(0xcbf2_9ce4_8422_2325_u64, |hash, byte| {
            (hash ^ u64::from(*byte)).wrapping_mul(0x100_0000_01b3)
        });
    let directory = findings.join(format!("{}-{hash:016x}", kind.name()));
    std::fs::create_dir_all(&directory)?;
    target.write(input, &directory)?;
    std::fs::write(
        directory.join("finding.txt"),
        format!(
            "target: {}\nkind: {}\nvariant: {}\n\n{note}\n",
            target.name(),
            kind.name(),
            input.variant
        ),
    )?;
    Ok(directory)
}

/// Reads back an input saved by [`save_finding`] (or a seed directory holding the target's
/// files).
pub fn load_finding(target: &dyn Target, directory: &Path) -> anyhow::Result<Input> {
    let parts = target
        .files()
        .iter()
        .map(|file| {
            std::fs::read(directory.join(file.name)).map_err(|error| {
                anyhow::anyhow!("{}: {error}", directory.join(file.name).display())
            })
        })
        .collect::<anyhow::Result<_>>()?;
    let note = std::fs::read_to_string(directory.join("finding.txt")).unwrap_or_default();
    let variant = note
        .lines()
        .find_map(|line| line.strip_prefix("variant: "))
        .and_then(|text| text.trim().parse().ok())
        .unwrap_or(0);
    Ok(Input { parts, variant })
}

/// Whether a reader's error message names the file it read: some path inside `work`, the
/// directory the input's files were written to.
pub fn names_its_file(message: &str, work: &Path) -> bool {
    message.contains(&work.display().to_string())
}

/// The message with what varies between inputs of the same kind blanked out: the work
/// directory, numbers and quoted text.
pub fn normalise_message(message: &str, work: &Path) -> String {
    let message = message.replace(&work.display().to_string(), "<file>");
    let mut normalised = String::with_capacity(message.len());
    let mut quote: Option<char> = None;
    let mut in_number = false;
    for character in message.chars() {
        match quote {
            Some(closing) if character == closing => {
                normalised.push(character);
                quote = None;
            }
            Some(_) => {}
            None if matches!(character, '`' | '"' | '\'') => {
                normalised.push(character);
                normalised.push('…');
                quote = Some(character);
            }
            None if character.is_ascii_digit() => {
                if !in_number {
                    normalised.push('N');
                }
                in_number = true;
                continue;
            }
            None => normalised.push(character),
        }
        in_number = false;
    }
    normalised.chars().take(200).collect()
}

/// Runs `target` until the budget is spent, reporting to `reports`.
pub fn run_worker(
    target: &dyn Target,
    options: &WorkerOptions,
    reports: &mut dyn Reports,
) -> anyhow::Result<WorkerSummary> {
    let seeds = target.seeds(options.corpus)?;
    anyhow::ensure!(
        !seeds.is_empty(),
        "the corpus {} holds no seed",
        options.corpus.display()
    );
    let max_length = seeds
        .iter()
        .flat_map(|seed| seed.parts.iter().map(Vec::len))
        .max()
        .unwrap_or(0)
        .saturating_mul(2)
        .max(1 << 16);
    let mut mutator = Mutator::new(Pcg64Mcg::seed_from_u64(options.seed), max_length);
    let mut corpus: Vec<Input> = seeds.clone();
    let work = options.work;
    if work.exists() {
        std::fs::remove_dir_all(work)?;
    }
    std::fs::create_dir_all(work)?;
    std::fs::create_dir_all(options.findings)?;

    let watchdog = Arc::new(Watchdog {
        origin: Instant::now(),
        execution_started: AtomicU64::new(0),
        stopped: AtomicBool::new(false),
    });
    let current_input: Arc<Mutex<Option<Input>>> = Arc::new(Mutex::new(None));
    spawn_watchdog(target, options, &watchdog, &current_input);

    reports.line("started");
    let started = Instant::now();
    let mut summary = WorkerSummary::default();
    let mut counts = [0u64; FindingKind::ALL.len()];
    let mut saved_places: BTreeSet<(FindingKind, String)> = BTreeSet::new();
    let mut last_report = Instant::now();
    loop {
        let finished = match options.budget {
            Budget::Time(limit) => started.elapsed() >= limit,
            Budget::Executions(limit) => summary.executions >= limit,
        };
        if finished {
            break;
        }
        let is_seed = (summary.executions as usize) < seeds.len();
        let input = if is_seed {
            seeds[summary.executions as usize].clone()
        } else {
            mutant(target, &corpus, &mut mutator)
        };
        target.write(&input, work)?;
        *current_input
            .lock()
            .unwrap_or_else(|poison| poison.into_inner()) = Some(input.clone());

        watchdog.begin();
        let execution_started = Instant::now();
        let outcome = read_recording_panics(target, &input, work);
        let took = execution_started.elapsed();
        watchdog.end();
        summary.executions += 1;

        let mut finding: Option<(FindingKind, String, String)> = None;
        match outcome {
            Ok(Ok(())) => {
                summary.accepted += 1;
                if !is_seed && mutator.rng().random_ratio(1, 64) {
                    keep(&mut corpus, seeds.len(), input.clone(), &mut mutator);
                }
            }
            Ok(Err(message)) => {
                if is_seed {
                    reports.line(&format!("rejected-seed {}", message.replace('\n', " ")));
                    summary.rejected_seeds.push(message.clone());
                }
                let normalised = normalise_message(&message, work);
                if !names_its_file(&message, work) {
                    finding = Some((FindingKind::Unnamed, normalised.clone(), message.clone()));
                }
                if summary.messages.insert(normalised.clone()) {
                    reports.line(&format!("message {}", normalised.replace('\n', " ")));
                    if !is_seed {
                        keep(&mut corpus, seeds.len(), input.clone(), &mut mutator);
                    }
                }
            }
            Err(message) => {
                let place = message
                    .rsplit_once(" (at ")
                    .map_or(message.clone(), |(_, place)| place.to_owned());
                finding = Some((FindingKind::Panic, place, message));
            }
        }
        if finding.is_none() && took > SLOW_AFTER {
            finding = Some((
                FindingKind::Slow,
                String::new(),
                format!("the reader took {:.1} s", took.as_secs_f64()),
            ));
        }
        if let Some((kind, place, note)) = finding {
            counts[kind as usize] += 1;
            // Only the first finding of each kind and place is saved; all are counted.
            if saved_places.insert((kind, place)) {
                let directory = save_finding(target, &input, options.findings, kind, &note)?;
                reports.line(&format!("finding {} {}", kind.name(), directory.display()));
            }
        }
        if last_report.elapsed() >= Duration::from_millis(500) {
            report_progress(reports, &summary);
            last_report = Instant::now();
        }
    }
    watchdog.stopped.store(true, Ordering::SeqCst);
    report_progress(reports, &summary);
    let written: Vec<String> = counts.iter().map(u64::to_string).collect();
    reports.line(&format!("counts {}", written.join(" ")));
    summary.findings = FindingKind::ALL
        .into_iter()
        .map(|kind| (kind, counts[kind as usize]))
        .collect();
    Ok(summary)
}

fn report_progress(reports: &mut dyn Reports, summary: &WorkerSummary) {
    reports.line(&format!("executions {}", summary.executions));
    reports.line(&format!("accepted {}", summary.accepted));
}

/// A mutant of a random corpus entry, spliced with another.
fn mutant(target: &dyn Target, corpus: &[Input], mutator: &mut Mutator) -> Input {
    let parent = &corpus[mutator.rng().random_range(0..corpus.len())];
    let other = &corpus[mutator.rng().random_range(0..corpus.len())];
    let mut input = parent.clone();
    let part = mutator.rng().random_range(0..input.parts.len());
    let text = target.is_text(part, &input.parts[part]);
    let splice_partner = other.parts.get(part).map_or(&[][..], Vec::as_slice);
    mutator.mutate(&mut input.parts[part], text, splice_partner);
    input
}

/// Adds `input` to the corpus, replacing a random non-seed entry once it is full.
fn keep(corpus: &mut Vec<Input>, seeds: usize, input: Input, mutator: &mut Mutator) {
    if corpus.len() < seeds + CORPUS_CAPACITY {
        corpus.push(input);
    } else {
        let index = mutator.rng().random_range(seeds..corpus.len());
        corpus[index] = input;
    }
}

/// Watches the executions from a thread of its own: one that runs past [`HANG_AFTER`] is saved
/// as a hang, and the worker exits with [`HANG_EXIT_CODE`] (a reader cannot be stopped from
/// outside its thread).
fn spawn_watchdog(
    target: &dyn Target,
    options: &WorkerOptions,
    watchdog: &Arc<Watchdog>,
    current_input: &Arc<Mutex<Option<Input>>>,
) {
    let watchdog = Arc::clone(watchdog);
    let current_input = Arc::clone(current_input);
    let findings = options.findings.to_path_buf();
    // The target is borrowed; the hang's files are the work directory's, copied by name.
    let files: Vec<&'static str> = target.files().iter().map(|file| file.name).collect();
    let target_name = target.name();
    let work = options.work.to_path_buf();
    std::thread::spawn(move || {
        while !watchdog.stopped.load(Ordering::SeqCst) {
            std::thread::sleep(Duration::from_millis(200));
            let Some(running) = watchdog.running_for() else {
                continue;
            };
            if running <= HANG_AFTER {
                continue;
            }
            let variant = current_input
                .lock()
                .unwrap_or_else(|poison| poison.into_inner())
                .as_ref()
                .map_or(0, |input| input.variant);
            let directory = findings.join(format!("hang-{}", std::process::id()));
            let saved = std::fs::create_dir_all(&directory).and_then(|()| {
                for file in &files {
                    std::fs::copy(work.join(file), directory.join(file))?;
                }
                std::fs::write(
                    directory.join("finding.txt"),
                    format!(
                        "target: {target_name}\nkind: hang\nvariant: {variant}\n\nthe reader \
                         ran for more than {} s\n",
                        HANG_AFTER.as_secs()
                    ),
                )
            });
            let mut stdout = std::io::stdout();
            match saved {
                Ok(()) => stdout.line(&format!("finding hang {}", directory.display())),
                Err(error) => stdout.line(&format!("finding hang (not saved: {error})")),
            }
            std::process::exit(HANG_EXIT_CODE);
        }
    });
}

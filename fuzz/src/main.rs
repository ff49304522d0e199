//! The `vxn-fuzz` command line.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::{Parser, Subcommand};
use vxn_fuzz::supervisor::{
    RunSettings, default_directories, limit_memory, report_details, report_table, supervise,
};
use vxn_fuzz::targets::{TARGET_NAMES, target};
use vxn_fuzz::worker::{Budget, WorkerOptions, load_finding, run_worker};

#[derive(Parser)]
#[command(
    name = "vxn-fuzz",
    about = "Fuzzes vxn-engine's readers of outside data"
)]
struct Arguments {
    #[command(subcommand)]
    command: Commands,
}

/// Where seeds, findings and work files live, and the limits of a run.
#[derive(clap::Args)]
struct RunArguments {
    /// Seconds of fuzzing per target.
    #[arg(long)]
    seconds: u64,
    /// Seeds every random choice of the run.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The seed corpus root (`fuzz/corpus` by default).
    #[arg(long)]
    corpus: Option<PathBuf>,
    /// Where findings are saved (`fuzz/findings` by default).
    #[arg(long)]
    findings: Option<PathBuf>,
    /// The address-space limit of each worker process, mebibytes.
    #[arg(long, default_value_t = 2048)]
    memory_mebibytes: u64,
}

impl RunArguments {
    fn settings(&self) -> RunSettings {
        let (corpus, findings, work) = default_directories();
        RunSettings {
            seconds: self.seconds,
            seed: self.seed,
            corpus: self.corpus.clone().unwrap_or(corpus),
            findings: self.findings.clone().unwrap_or(findings),
            work,
            memory_mebibytes: self.memory_mebibytes,
        }
    }
}

#[derive(Subcommand)]
enum Commands {
    /// Fuzzes one target.
    Run {
        /// scenario, episodes, wav, sofa, glb, checkpoint or optimizer-state.
        target: String,
        #[command(flatten)]
        run: RunArguments,
    },
    /// Fuzzes every target for the same time, `--jobs` at once, and prints one table.
    All {
        #[command(flatten)]
        run: RunArguments,
        /// Targets fuzzed at the same time.
        #[arg(long, default_value_t = 1)]
        jobs: usize,
    },
    /// Reruns the reader on a finding's files and prints what it returns.
    Replay {
        target: String,
        /// A directory saved under `fuzz/findings/TARGET/`.
        directory: PathBuf,
    },
    /// Rewrites the generated seeds of `fuzz/corpus` (episodes, wav, checkpoint,
    /// optimizer-state).
    SeedCorpus {
        /// The corpus root (`fuzz/corpus` by default).
        #[arg(long)]
        corpus: Option<PathBuf>,
    },
    /// Writes a target's seeds, each encoded as one buffer, for the coverage-guided fuzzer in
    /// `fuzz/coverage/` (libFuzzer), which starts from them.
    EncodeSeeds {
        target: String,
        /// The directory the encoded seeds are written to, `seed-{index}` each.
        output: PathBuf,
        /// The corpus root (`fuzz/corpus` by default).
        #[arg(long)]
        corpus: Option<PathBuf>,
    },
    /// Runs inside a worker process that the supervisor starts; not for direct use.
    #[command(hide = true)]
    Worker {
        target: String,
        #[arg(long)]
        seed: u64,
        #[arg(long)]
        seconds: f64,
        #[arg(long)]
        work: PathBuf,
        #[arg(long)]
        findings: PathBuf,
        #[arg(long)]
        corpus: PathBuf,
        #[arg(long)]
        memory_mebibytes: u64,
    },
}

fn main() -> ExitCode {
    match execute(Arguments::parse().command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::from(1)
        }
    }
}

fn execute(command: Commands) -> anyhow::Result<()> {
    match command {
        Commands::Run { target, run } => {
            let report = supervise(&target, &run.settings())?;
            let reports = [report];
            print!("{}{}", report_table(&reports), report_details(&reports));
            Ok(())
        }
        Commands::All { run, jobs } => {
            let settings = run.settings();
            let reports = run_all(&settings, jobs.max(1))?;
            print!("{}{}", report_table(&reports), report_details(&reports));
            Ok(())
        }
        Commands::Replay {
            target: name,
            directory,
        } => {
            let target = target(&name)?;
            let input = load_finding(target.as_ref(), &directory)?;
            let work = std::env::temp_dir().join(format!("vxn-fuzz-replay-{}", std::process::id()));
            std::fs::create_dir_all(&work)?;
            target.write(&input, &work)?;
            let outcome = target.read(&input, &work);
            std::fs::remove_dir_all(&work)?;
            match outcome {
                Ok(()) => println!("accepted"),
                Err(message) => println!("rejected: {message}"),
            }
            Ok(())
        }
        Commands::SeedCorpus { corpus } => {
            let corpus = corpus.unwrap_or_else(|| default_directories().0);
            vxn_fuzz::seeds::write_seed_corpus(&corpus)
        }
        Commands::EncodeSeeds {
            target: name,
            output,
            corpus,
        } => {
            let target = target(&name)?;
            let corpus = corpus.unwrap_or_else(|| default_directories().0);
            let written = vxn_fuzz::single_buffer::write_encoded_seeds(
                target.as_ref(),
                &corpus.join(target.name()),
                &output,
            )?;
            println!("{written} seeds of {name} written to {}", output.display());
            Ok(())
        }
        Commands::Worker {
            target: name,
            seed,
            seconds,
            work,
            findings,
            corpus,
            memory_mebibytes,
        } => {
            let target = target(&name)?;
            limit_memory(memory_mebibytes)?;
            let options = WorkerOptions {
                seed,
                budget: Budget::Time(Duration::from_secs_f64(seconds.max(0.0))),
                work: &work,
                findings: &findings,
                corpus: &corpus,
            };
            run_worker(target.as_ref(), &options, &mut std::io::stdout()).map(drop)
        }
    }
}

/// Fuzzes every target, `jobs` at a time, each for the run's seconds; the reports come in
/// [`TARGET_NAMES`] order.
fn run_all(
    settings: &RunSettings,
    jobs: usize,
) -> anyhow::Result<Vec<vxn_fuzz::supervisor::TargetReport>> {
    let mut reports = Vec::new();
    for group in TARGET_NAMES.chunks(jobs) {
        let group_reports: Vec<anyhow::Result<_>> = std::thread::scope(|scope| {
            let handles: Vec<_> = group
                .iter()
                .map(|name| scope.spawn(move || supervise(name, settings)))
                .collect();
            handles
                .into_iter()
                .map(|handle| {
                    handle
                        .join()
                        .unwrap_or_else(|_| Err(anyhow::anyhow!("a supervisor panicked")))
                })
                .collect()
        });
        for report in group_reports {
            let report = report?;
            eprint!("{}", report_table(std::slice::from_ref(&report)));
            reports.push(report);
        }
    }
    Ok(reports)
}

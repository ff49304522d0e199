//! The `vxn-engine` command line.

use std::process::ExitCode;

use clap::Parser;
use vxn_engine::cli::Command;

/// mimalloc instead of glibc's allocator: in long runs the audio cache evicts and refills entries
/// of many sizes from every thread, and glibc's per-thread arenas keep the freed space. In an
/// hour's soak of bench-policy (64 slots, a 256 MiB cache) peak memory grew by 12 % after
/// warm-up with glibc, still rising at 40 minutes, and by 4.7 % with mimalloc, flat after 18.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> ExitCode {
    let command = Command::parse();
    match command.execute() {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::FAILURE
        }
    }
}

//! The `vxn-engine` command line.

use std::process::ExitCode;

use clap::Parser;
use vxn_engine::cli::Command;

/// mimalloc instead of glibc's allocator: in long runs the audio cache evicts and refills entries
/// of many sizes from every thread, and glibc's per-thread arenas keep the freed space. In an
/// hour's soak of bench-policy (64 slots, a 256 MiB cache) peak memory grew by 12 % after
/// warm-up with glibc, still rising at 40 minutes, and by 4.7 % with mimalloc, flat after 18.
/// [`disable_transparent_huge_pages`] lowers it further.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// Keeps this process on 4 KiB pages. mimalloc backs its segments with transparent huge pages,
/// and a 2 MiB page stays resident while any of its 4 KiB pages is in use, so every step's
/// freed buffers kept huge pages resident: in one hour's soak of bench-policy (64 slots, a
/// 256 MiB cache) 1 GiB of the 1.2 GiB resident were huge pages. Without them peak RSS was
/// 12 % lower at the same speed. A user's `MIMALLOC_ALLOW_THP` decides instead (mimalloc reads
/// it; 1 keeps huge pages). Runs before any other thread starts.
fn disable_transparent_huge_pages() {
    #[cfg(target_os = "linux")]
    if std::env::var_os("MIMALLOC_ALLOW_THP").is_none() {
        // SAFETY: prctl with PR_SET_THP_DISABLE only sets a flag of this process; its result
        // is ignored, since a kernel without it simply keeps transparent huge pages.
        unsafe { libc::prctl(libc::PR_SET_THP_DISABLE, 1, 0, 0, 0) };
    }
}

fn main() -> ExitCode {
    disable_transparent_huge_pages();
    let command = Command::parse();
    match command.execute() {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::FAILURE
        }
    }
}

//! The `vxn-engine` command line.

use std::process::ExitCode;

use clap::Parser;
use vxn_engine::cli::Command;

/// mimalloc instead of glibc's allocator: in long runs the audio cache evicts and refills entries
/// of many sizes from every thread, and glibc's per-thread arenas keep the freed space. In an
/// hour's soak of bench-policy (64 slots, a 256 MiB cache) peak memory grew by 12 % after
/// warm-up with glibc, still rising at 40 minutes, and by 4.7 % with mimalloc, flat after 18.
/// [`return_freed_memory_promptly`] tunes it further.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// The index of `mi_option_purge_delay` in mimalloc's `mi_option_t` (`mimalloc.h`), which its
/// Rust bindings leave unnamed: milliseconds between freeing memory and returning it to the
/// system.
const PURGE_DELAY_OPTION: libmimalloc_sys::mi_option_t = 15;

/// Makes the allocator give freed memory back to the system at once, in base pages: mimalloc
/// otherwise waits a second before returning it (`purge_delay`), and asks for transparent huge
/// pages (`allow_thp`), which stay resident as long as one of their 4 KiB pages is in use. Both
/// kept RSS well above the live memory in long runs, where every step frees and reallocates
/// buffers of many sizes across threads. Variables a user sets (`MIMALLOC_PURGE_DELAY`,
/// `MIMALLOC_ALLOW_THP`) win. Runs before any other thread starts, as `mi_option_set` requires.
fn return_freed_memory_promptly() {
    if std::env::var_os("MIMALLOC_PURGE_DELAY").is_none() {
        // SAFETY: an option set before other threads start; 0 is a valid delay.
        unsafe { libmimalloc_sys::mi_option_set(PURGE_DELAY_OPTION, 0) };
    }
    #[cfg(target_os = "linux")]
    if std::env::var_os("MIMALLOC_ALLOW_THP").is_none() {
        // SAFETY: prctl with PR_SET_THP_DISABLE only sets a flag of this process; its result
        // is ignored, since a kernel without it simply keeps transparent huge pages.
        unsafe { libc::prctl(libc::PR_SET_THP_DISABLE, 1, 0, 0, 0) };
    }
}

fn main() -> ExitCode {
    return_freed_memory_promptly();
    let command = Command::parse();
    match command.execute() {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_purge_delay_option_is_mimallocs_purge_delay() {
        // mimalloc's default purge delay is 1000 ms, a value no other option of `mi_option_t`
        // has by default, so this fails if the index names another option.
        if std::env::var_os("MIMALLOC_PURGE_DELAY").is_none() {
            // SAFETY: reading an option.
            assert_eq!(
                unsafe { libmimalloc_sys::mi_option_get(PURGE_DELAY_OPTION) },
                1000
            );
        }
    }
}

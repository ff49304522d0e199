//! The commands of the command line, one file each.

mod agent_info;
mod audio;
mod bench;
mod generate_dataset;
mod render;
mod run;

pub use agent_info::agent_info;
pub use audio::audio;
pub use bench::{BenchReport, bench, measure};
pub use generate_dataset::generate_dataset;
pub use render::render;
pub use run::{RunOverrides, RunReport, evaluate, run};

/// Peak resident memory of this process so far, bytes (Linux `VmHWM`; 0 where unavailable).
pub fn peak_rss_bytes() -> u64 {
    let Ok(status) = std::fs::read_to_string("/proc/self/status") else {
        return 0;
    };
    status
        .lines()
        .find_map(|line| line.strip_prefix("VmHWM:"))
        .and_then(|value| {
            value
                .trim()
                .trim_end_matches("kB")
                .trim()
                .parse::<u64>()
                .ok()
        })
        .map_or(0, |kilobytes| kilobytes * 1024)
}

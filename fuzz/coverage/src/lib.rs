//! The shared body of the coverage-guided fuzz targets: each libFuzzer input is one
//! [`vxn_fuzz::single_buffer`] buffer for one of vxn-fuzz's targets, whose real reader runs on
//! its files. The target is built once per process, and its files are written into a work
//! directory of its own under the temporary directory.

use std::cell::OnceCell;
use std::path::PathBuf;

use vxn_fuzz::targets::{Target, target};

/// A built target and the directory its inputs' files are written to.
struct Prepared {
    target: Box<dyn Target>,
    work: PathBuf,
}

thread_local! {
    /// libFuzzer calls a target from one thread, so one prepared target per thread is one per
    /// process.
    static PREPARED: OnceCell<Prepared> = const { OnceCell::new() };
}

/// Runs vxn-fuzz's target `name` on the input encoded in `data`, panicking at a finding (see
/// [`vxn_fuzz::single_buffer::check`]).
pub fn fuzz_one(name: &str, data: &[u8]) {
    PREPARED.with(|cell| {
        let prepared = cell.get_or_init(|| {
            let work = std::env::temp_dir()
                .join(format!("vxn-fuzz-coverage-{name}-{}", std::process::id()));
            std::fs::create_dir_all(&work)
                .unwrap_or_else(|error| panic!("creating {}: {error}", work.display()));
            let target = target(name)
                .unwrap_or_else(|error| panic!("building the {name} target: {error:#}"));
            Prepared { target, work }
        });
        vxn_fuzz::single_buffer::check(prepared.target.as_ref(), data, &prepared.work);
    });
}

//! What a test does when a system package it needs (Mesa's lavapipe, the KEMAR HRTF set) is
//! missing: skip visibly on a developer's machine, fail under CI. Public for the tests of the
//! crates above this one.

use std::io::Write;

/// The environment variable CI sets; with it, a missing package fails the test instead of
/// skipping it, so that CI never passes without running every test.
const CI: &str = "CI";

/// Handles a test's missing system package: under CI (`CI` set and not `false`/`0`) the test
/// fails with `error` and the package to install; otherwise one line naming the test and the
/// package goes straight to the terminal, and the caller returns without testing.
///
/// The line is written to the standard error handle rather than with `eprintln!`, which the test
/// harness captures and hides for passing tests.
pub fn skip_or_fail_without(package: &str, error: &dyn std::fmt::Display) {
    let test = std::thread::current()
        .name()
        .unwrap_or("a test")
        .to_string();
    if std::env::var(CI).is_ok_and(|value| !matches!(value.as_str(), "" | "0" | "false")) {
        panic!("{error}\n({test} needs the system package {package}: apt install {package})");
    }
    let line = format!(
        "skipped {test}: needs the system package {package} (apt install {package}); {error}\n"
    );
    let _ = std::io::stderr().write_all(line.as_bytes());
}

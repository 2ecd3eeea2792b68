//! Every command's `--help` and `-h` list examples, one command a line, and
//! every example runs as written from the repository root.
//!
//! The examples run in order in a scratch folder that links the
//! repository's `mission_specs/` and `scripts/` (so outputs land there, and
//! a later example may use an earlier one's file, as
//! `aircraft show --aircraft my_uav.toml` uses what `--write` wrote), with
//! the test build of `morphwing` first on `PATH`, through `sh -c` (as pasted
//! into a shell: `*.toml` expands, `# …` is a comment). Two changes only,
//! for time: a holding map's `--hold 60` flies 6 s per point, and a `serve`
//! example stops after 2 s of wall clock (`--duration 2`). The `serve`
//! examples bind the default ports (PX4's 14580/18570 + instance), so they
//! need those free; `mission run … --via udpout:127.0.0.1:14580` gets a
//! `serve --lockstep` started for it.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The commands whose help is read: `[]` is `morphwing` itself.
const COMMANDS: &[&[&str]] = &[
    &[],
    &["sim"],
    &["trim"],
    &["trim-space"],
    &["turbulence"],
    &["stability"],
    &["profiles"],
    &["serve"],
    &["dialect"],
    &["mission"],
    &["mission", "run"],
    &["mission", "list"],
    &["aircraft"],
    &["aircraft", "show"],
];

fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_morphwing"))
}

fn help(args: &[&str], flag: &str) -> String {
    let out = Command::new(bin())
        .args(args)
        .arg(flag)
        .output()
        .expect("run morphwing --help");
    assert!(out.status.success(), "{args:?} {flag}: {:?}", out.status);
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn examples(text: &str) -> Vec<String> {
    text.lines()
        .map(str::trim_start)
        .filter(|l| l.starts_with("morphwing "))
        .map(str::to_owned)
        .collect()
}

/// Every subcommand `morphwing --help` lists is in [`COMMANDS`] (a new
/// one cannot go untested).
#[test]
fn every_command_is_covered() {
    let top = help(&[], "--help");
    let listed: Vec<&str> = top
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .collect();
    assert!(listed.len() >= 9, "{listed:?} in\n{top}");
    for c in listed {
        assert!(
            COMMANDS.iter().any(|a| a.first() == Some(&c)),
            "`morphwing {c}` is not in COMMANDS"
        );
    }
}

/// Each help has examples, one command a line (clap joins doc-comment lines
/// into one paragraph unless told not to: pasted, everything after the
/// first `#` was a comment), and `-h` shows the same ones as `--help`.
#[test]
fn help_examples_are_one_command_a_line_in_both_helps() {
    for args in COMMANDS {
        let long = help(args, "--help");
        let short = help(args, "-h");
        let ex = examples(&long);
        assert!(!ex.is_empty(), "{args:?}: no examples in\n{long}");
        for l in &ex {
            assert_eq!(l.matches("morphwing ").count(), 1, "{args:?}: {l}");
        }
        assert_eq!(examples(&short), ex, "{args:?}: -h and --help differ");
    }
}

/// The example as the test runs it (see the module docs).
fn shortened(example: &str) -> String {
    let (cmd, comment) = match example.find(" #") {
        Some(i) => example.split_at(i),
        None => (example, ""),
    };
    let mut cmd = cmd.trim_end().replace("--hold 60", "--hold 6");
    if cmd.starts_with("morphwing serve") {
        cmd.push_str(" --duration 2");
    }
    format!("{cmd}{comment}")
}

/// What an example must exit with: 0, or 1 for a `mission run` that
/// flies the paper's open-loop maneuvers (some fail their criteria by
/// design: the README's paper table).
fn allowed_status(example: &str) -> &'static [i32] {
    if example.contains("mission run") && !example.contains("examples/") {
        &[0, 1]
    } else {
        &[0]
    }
}

fn wait_with_timeout(mut child: Child, limit: Duration) -> (Option<i32>, String, String) {
    let t0 = Instant::now();
    loop {
        match child.try_wait() {
            Ok(Some(_)) => break,
            Ok(None) if t0.elapsed() > limit => {
                let _ = child.kill();
                break;
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(20)),
            Err(_) => break,
        }
    }
    match child.wait_with_output() {
        Ok(o) => (
            o.status.code(),
            String::from_utf8_lossy(&o.stdout).into_owned(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        ),
        Err(e) => (None, String::new(), e.to_string()),
    }
}

fn scratch() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("morphwing-help-examples-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for d in ["mission_specs", "scripts"] {
        std::os::unix::fs::symlink(root.join(d), dir.join(d))
            .expect("link into the scratch folder");
    }
    dir
}

#[test]
fn every_help_example_runs_as_written() {
    let mut all = Vec::new();
    let mut seen = BTreeSet::new();
    for args in COMMANDS {
        for e in examples(&help(args, "--help")) {
            if seen.insert(e.clone()) {
                all.push(e);
            }
        }
    }
    assert!(all.len() >= 30, "{} examples", all.len());
    let dir = scratch();
    let bin_dir = bin().parent().expect("binary folder").to_path_buf();
    let path = format!(
        "{}:{}",
        bin_dir.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let mut failures = Vec::new();
    for e in &all {
        let cmd = shortened(e);
        // A running vehicle for the example that talks to one.
        let server = cmd.contains("--via udpout:127.0.0.1:14580").then(|| {
            let s = Command::new(bin())
                // In lockstep: the mission steps it, so the example's
                // verdict does not depend on how busy the machine is (at
                // --speedup 10 a loaded machine's pacing once took the
                // hold past its 0.001 rad criterion).
                .args(["serve", "--lockstep", "--duration", "60", "--quiet"])
                .current_dir(&dir)
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .expect("start serve");
            std::thread::sleep(Duration::from_millis(700));
            s
        });
        let t0 = Instant::now();
        let child = Command::new("sh")
            .arg("-c")
            .arg(&cmd)
            .current_dir(&dir)
            .env("PATH", &path)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("sh");
        let (code, out, err) = wait_with_timeout(child, Duration::from_secs(300));
        if let Some(mut s) = server {
            let _ = s.kill();
            let _ = s.wait();
        }
        eprintln!("{:6.1} s  {cmd}", t0.elapsed().as_secs_f64());
        let ok = code.is_some_and(|c| allowed_status(e).contains(&c));
        if !ok || (out.trim().is_empty() && err.trim().is_empty()) {
            let tail = |s: &str| {
                let l: Vec<&str> = s.lines().collect();
                l[l.len().saturating_sub(8)..].join("\n  ")
            };
            failures.push(format!(
                "{cmd}\n  exit {code:?}; stdout ends:\n  {}\n  stderr ends:\n  {}",
                tail(&out),
                tail(&err)
            ));
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        failures.is_empty(),
        "{} of {} examples failed:\n{}",
        failures.len(),
        all.len(),
        failures.join("\n")
    );
}

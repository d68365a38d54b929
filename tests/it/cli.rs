//! Integration tests: the command-line surface as a whole — `--help` and
//! `--version` on every command, and the
//! committed man pages and shell completions being up to date.
use std::collections::BTreeMap;
use std::path::Path;

use crate::common::{rcv_est, root};

/// `--help` on the binary and on every subcommand it lists (clap's own
/// consistency check is a unit test of the binary, `cli::tests`).
#[test]
fn help_works_for_every_subcommand() {
    let out = rcv_est().arg("--help").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    let commands = text
        .split("Commands:")
        .nth(1)
        .and_then(|t| t.split("Options:").next())
        .expect("a Commands section");
    let subs: Vec<&str> = commands
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .filter(|s| *s != "help")
        .collect();
    for sub in ["fuse", "cep", "plot", "report", "simulate", "inspect"] {
        assert!(
            subs.contains(&sub),
            "SPEC command `{sub}` missing: {subs:?}"
        );
    }
    rcv_est().arg("--version").assert().success();
    for sub in &subs {
        let out = rcv_est().args([sub, "--help"]).output().unwrap();
        assert!(out.status.success(), "`{sub} --help`: {out:?}");
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains("Usage: rcv-est"), "`{sub} --help`: {text}");
    }
}

#[test]
fn usage_errors_exit_2() {
    rcv_est().arg("no-such-command").assert().code(2);
    rcv_est()
        .args(["inspect", "--no-such-flag", "x"])
        .assert()
        .code(2);
}

/// File name → contents of every file in `dir`.
fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect()
}

/// Regenerates with `args` into a temp dir and compares with the committed `dir`.
fn assert_up_to_date(committed: &str, args: &[&str], fix: &str) {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    rcv_est().args(args).arg(&out).assert().success();
    let fresh = files(&out);
    let old = files(&root().join(committed));
    assert!(!fresh.is_empty());
    let names = |m: &BTreeMap<String, Vec<u8>>| m.keys().cloned().collect::<Vec<_>>();
    assert_eq!(
        names(&old),
        names(&fresh),
        "{committed}/ is stale: run `{fix}`"
    );
    for (name, text) in &fresh {
        assert!(
            old[name] == *text,
            "{committed}/{name} is stale: run `{fix}`"
        );
    }
}

#[test]
fn man_pages_are_up_to_date() {
    assert_up_to_date("man", &["man"], "cargo run -- man man/");
}

#[test]
fn completions_are_up_to_date() {
    assert_up_to_date(
        "completions",
        &["completions", "--dir"],
        "cargo run -- completions --dir completions/",
    );
}

#[test]
fn completion_script_to_stdout() {
    let out = rcv_est().args(["completions", "fish"]).output().unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("complete -c rcv-est"));
}

/// A reader that closes the pipe (`rcv-est cep … --json | head -c 0`) ends
/// the output, not the run: exit 0 and no panic on stderr, whatever the
/// subcommand that prints (before, `println!` panicked on EPIPE).
#[test]
fn a_closed_stdout_pipe_is_not_a_panic() {
    let log = root().join("sample-logs/comma2k19-rav4");
    let d = tempfile::tempdir().unwrap();
    let cases: Vec<Vec<std::ffi::OsString>> = vec![
        vec!["inspect".into(), log.clone().into()],
        vec!["fuse".into(), "--print-config".into()],
        vec![
            "calibrate".into(),
            log.clone().into(),
            "--vehicle".into(),
            "rav4".into(),
            "--json".into(),
            "-o".into(),
            d.path().join("cal.toml").into(),
        ],
    ];
    for args in cases {
        let bin = assert_cmd::cargo::cargo_bin("rcv-est");
        let mut child = std::process::Command::new(bin)
            .arg("-q")
            .args(&args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // Close the read end before the command writes anything.
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{args:?}: {:?} {err}", out.status);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

//! The terminal: shell completions and manual pages, as a user installs
//! them, and the MTI wording of `regions` at M1 = M2.

mod common;
use common::*;

use std::process::Command;

const COMMANDS: [&str; 12] = [
    "simulate",
    "regions",
    "sweep",
    "merge",
    "plan",
    "slurm",
    "status",
    "compare",
    "reproduce",
    "stop",
    "completions",
    "man",
];

#[test]
fn completions_for_every_shell_name_every_command() {
    for shell in ["bash", "zsh", "fish", "elvish", "powershell"] {
        let o = landshark(&["completions", shell]);
        assert!(
            o.status.success(),
            "{shell}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let text = stdout(&o);
        for c in COMMANDS {
            assert!(text.contains(c), "{shell} script lacks {c}");
        }
        // Long flags, without the dashes (fish writes `-l mass-ratio`).
        for flag in ["mass-ratio", "shard", "resume"] {
            assert!(text.contains(flag), "{shell} script lacks {flag}");
        }
    }
    let o = landshark(&["completions", "tcsh"]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "an unknown shell is a usage error"
    );
}

/// The bash script, sourced in a real bash, completes commands and flags.
#[test]
fn bash_completion_completes() {
    if Command::new("bash").arg("--version").output().is_err() {
        eprintln!("no bash on this machine: skipped");
        return;
    }
    let script = stdout(&landshark(&["completions", "bash"]));
    let complete = |words: &str, cword: usize| {
        let prog = format!(
            "{script}\nCOMP_WORDS=({words}); COMP_CWORD={cword}; \
             _landshark landshark \"${{COMP_WORDS[$COMP_CWORD]}}\" \"${{COMP_WORDS[$COMP_CWORD-1]}}\"; \
             printf '%s\\n' \"${{COMPREPLY[@]}}\""
        );
        let o = Command::new("bash").arg("-c").arg(prog).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        stdout(&o)
    };
    let words: Vec<String> = complete("landshark sw", 1)
        .lines()
        .map(String::from)
        .collect();
    assert_eq!(words, ["sweep"]);
    let flags = complete("landshark sweep --re", 2);
    assert!(flags.lines().any(|l| l == "--resume"), "{flags}");
    let shells = complete("landshark completions f", 2);
    assert_eq!(shells.trim(), "fish");
}

#[test]
fn man_page_on_stdout_and_one_page_per_command() {
    let o = landshark(&["man"]);
    assert!(o.status.success());
    let page = stdout(&o);
    assert!(page.contains(".TH landshark 1"), "{page}");
    for c in COMMANDS {
        assert!(
            page.contains(&format!("landshark\\-{c}")),
            "landshark(1) does not list {c}"
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let o = landshark(&["man", "--dir", dir.path().to_str().unwrap()]);
    assert!(o.status.success());
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let mut want: Vec<String> = COMMANDS
        .iter()
        .map(|c| format!("landshark-{c}.1"))
        .collect();
    want.push("landshark.1".into());
    want.sort();
    assert_eq!(
        names, want,
        "one page per command and nothing else (no temporaries)"
    );
    // Each page documents its own command's options.
    let sweep = std::fs::read_to_string(dir.path().join("landshark-sweep.1")).unwrap();
    assert!(sweep.contains(".TH landshark\\-sweep 1") || sweep.contains(".TH landshark-sweep 1"));
    for flag in ["resume", "shard", "threads"] {
        assert!(sweep.contains(flag), "landshark-sweep(1) lacks --{flag}");
    }
    let regions = std::fs::read_to_string(dir.path().join("landshark-regions.1")).unwrap();
    assert!(regions.contains("mass\\-ratio") && !regions.contains("resume"));
    // The stdout page is the file's.
    assert_eq!(
        std::fs::read_to_string(dir.path().join("landshark.1")).unwrap(),
        page
    );
    // A file where the directory should be: an input error, said plainly.
    let file = dir.path().join("landshark.1");
    let o = landshark(&["man", "--dir", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("give a directory"));
}

/// On the boundary line M2 L2 = M1 L1, where Lambda rounds to just below 1,
/// regions gives no MTI angle (the region keeps one sign), says why, and
/// `--json` agrees.
#[test]
fn regions_gives_no_mti_angle_on_a_boundary_line_whatever_the_rounding() {
    let point = [
        "regions",
        "--mass-ratio",
        "0.42169650342858223",
        "--length-ratio",
        "2.371373705661655",
    ];
    let text = stdout(&landshark(&point));
    assert!(text.contains("region: increasing"), "{text}");
    assert!(!text.contains("changes sign"), "{text}");
    assert!(text.contains("is 1 to rounding"), "{text}");
    let o = landshark(&[&point[..], &["--json"]].concat());
    // Read as text: serde_json's default float parsing is not correctly
    // rounded, and would read this Lambda as 1.
    let json = stdout(&o);
    assert!(json.contains("\"lambda\":0.9999999999999999"), "{json}");
    assert!(json.contains("\"mti_angle\":null"), "{json}");
}

/// At M1 = M2 Lambda is undefined; regions says so once, with the reason
/// there is no MTI angle, and the reason matches the region.
#[test]
fn regions_explains_once_why_there_is_no_mti_angle() {
    for (ell, sign, region) in [
        ("1", "rho_dot = 0 for every phi, as L2 = L1", "neutral"),
        ("0.5", "rho_dot < 0 for every phi, as L2 < L1", "decreasing"),
        ("2", "rho_dot > 0 for every phi, as L2 > L1", "increasing"),
    ] {
        let o = landshark(&["regions", "--mass-ratio", "1", "--length-ratio", ell]);
        assert!(o.status.success());
        let text = stdout(&o);
        assert_eq!(text.matches("MTI").count(), 1, "{text}");
        assert_eq!(text.matches("Lambda").count(), 1, "{text}");
        assert!(
            text.contains(&format!(
                "Lambda undefined (M1 = M2), so no MTI angle: {sign}"
            )),
            "{text}"
        );
        assert!(!text.contains(">= 1"), "{text}");
        assert!(text.contains(&format!("region: {region}")), "{text}");
    }
    // One ulp from M1 = M2, L1 = L2: neutral to rounding, and no line says
    // the sign is kept, or that the ratios are exactly equal.
    let text = stdout(&landshark(&[
        "regions",
        "--mass-ratio",
        "1.0000000000000002",
        "--length-ratio",
        "1",
    ]));
    assert!(
        text.contains("region: neutral") && text.contains("to rounding"),
        "{text}"
    );
    assert!(
        !text.contains("keeps its sign") && !text.contains("identically (M1"),
        "{text}"
    );
    // |Lambda| >= 1: the MTI line gives the value that rules the angle out.
    let text = stdout(&landshark(&[
        "regions",
        "--mass-ratio",
        "2",
        "--length-ratio",
        "2",
    ]));
    assert_eq!(text.matches("MTI").count(), 1, "{text}");
    assert!(
        text.contains("Lambda = -") && text.contains("never crosses Lambda"),
        "{text}"
    );
}

/// Runs `landshark args` with stdout a pipe whose reader is already gone,
/// as in `landshark ... | head -1` once head has exited.
fn to_closed_pipe(args: &[&str]) -> std::process::Output {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    command(args).stdout(writer).output().unwrap()
}

#[test]
fn a_closed_pipe_ends_the_run_quietly_with_the_status_of_sigpipe() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "s.toml",
        "name = \"t\"\n[grid]\nmass_ratio = { values = [0.5, 2.0] }\n\
         length_ratio = { values = [0.5] }\n[gait]\namplitude = [0.3]\nomega = [2.0]\ncycles = 1\n",
    );
    let out = dir.path().join("out");
    let cases: [Vec<&str>; 4] = [
        // The standard library's print! panics here unless handled.
        vec!["regions", "--mass-ratio", "2.1", "--length-ratio", "0.5"],
        vec!["plan", &spec, "--calibrate", "0"],
        // A write_all that returns the error.
        vec!["man"],
        // The sweep's summary comes after its files.
        vec![
            "sweep",
            &spec,
            "--out",
            out.to_str().unwrap(),
            "--threads",
            "1",
        ],
    ];
    for args in &cases {
        let o = to_closed_pipe(args);
        assert_eq!(o.status.code(), Some(141), "{args:?}: {}", stderr(&o));
        assert!(o.stderr.is_empty(), "{args:?}: {}", stderr(&o));
    }
    // The sweep finished before its summary met the closed pipe.
    let o = landshark(&["status", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["cells.parquet", "map.parquet", "map.png", "map.svg"] {
        assert!(out.join(f).exists(), "{f}");
    }
}

//! Hostile input, round 5: what the crowd command and `info --wgsl` write.
//! A format that cannot carry what the file holds says so, a name of no
//! format is refused, and a module that cannot be written whole leaves the
//! one there as it was.

mod common;
use common::bin;

/// Runs the command; returns (exit code, stdout, stderr).
fn run(args: &[&str]) -> (Option<i32>, String, String) {
    let out = bin().args(args).output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn usd_output_says_that_characters_stay_points() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.usda");
    let usd = |file: &str| {
        run(&[
            "crowd",
            file,
            "--frames",
            "3",
            "--device",
            "cpu",
            "-o",
            out.to_str().unwrap(),
        ])
    };
    let (code, _, err) = usd("examples/characters.json");
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("characters") && err.contains("not written to USD"),
        "{err}"
    );
    // the control: a crowd without characters has no such notice
    let (code, _, err) = usd("examples/crowd.json");
    assert_eq!(code, Some(0), "{err}");
    assert!(!err.contains("not written to USD"), "{err}");
}

#[test]
fn a_table_under_a_name_of_no_format_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.glb");
    let out = out.to_str().unwrap();
    let (code, _, err) = run(&["crowd", "examples/crowd.json", "--frames", "2", "-o", out]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("-o") && err.contains("--format"), "{err}");
    assert!(!std::path::Path::new(out).exists());
    // with --format the name is the user's
    let (code, _, err) = run(&[
        "crowd",
        "examples/crowd.json",
        "--frames",
        "2",
        "--device",
        "cpu",
        "--format",
        "csv",
        "-o",
        out,
    ]);
    assert_eq!(code, Some(0), "{err}");
    let text = std::fs::read_to_string(out).unwrap();
    assert!(text.starts_with("frame,t,agent"), "{text}");
}

#[test]
fn wgsl_modules_are_written_whole_or_not_at_all() {
    let dir = tempfile::tempdir().unwrap();
    // a file as the folder: named, with the reason
    let file = dir.path().join("plain");
    std::fs::write(&file, b"x").unwrap();
    let (code, _, err) = run(&["info", "--wgsl", file.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("plain") && err.contains("not a folder"),
        "{err}"
    );
    // under a file-size limit below the largest module, the module that was
    // there stays as it was and no partial file is left
    let out = dir.path().join("wgsl");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("sample.wgsl"), b"// kept\n").unwrap();
    #[cfg(unix)]
    {
        let (code, err) = common::run_limited("-f 30", &["info", "--wgsl", out.to_str().unwrap()]);
        assert_eq!(code, Some(1), "{err}");
        assert_eq!(
            std::fs::read(out.join("sample.wgsl")).unwrap(),
            b"// kept\n"
        );
        let partial: Vec<_> = std::fs::read_dir(&out)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().contains("partial"))
            .collect();
        assert!(partial.is_empty(), "{partial:?}");
    }
    // the control: without a limit every module is written
    let (code, _, err) = run(&["info", "--wgsl", out.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
    assert!(std::fs::metadata(out.join("sample.wgsl")).unwrap().len() > 30 * 1024);
    assert!(out.join("pipelines.json").is_file());
}

#[test]
fn a_table_tolerance_without_an_auto_table_is_refused() {
    let base = [
        "sample",
        "examples/walk.json",
        "--channel",
        "position",
        "--frames",
        "3",
        "--device",
        "cpu",
    ];
    let (code, out, err) =
        run(&[&base[..], &["--table", "64", "--table-tolerance", "1e-9"]].concat());
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("--table-tolerance") && err.contains("auto"),
        "{err}"
    );
    assert!(out.is_empty());
    // with --table auto it is the rule's tolerance; without it the default
    let (code, out, err) =
        run(&[&base[..], &["--table", "auto", "--table-tolerance", "1e-9"]].concat());
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("table_error"), "{out}");
    let (code, _, err) = run(&[&base[..], &["--table", "64"]].concat());
    assert_eq!(code, Some(0), "{err}");
}

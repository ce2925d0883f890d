//! `girth clear` and `girth clear merge` run as a user runs them: two small rounds (three
//! objects, seed 4242, run once for all the tests here) end to end, determinism, shards merged,
//! and bad flags.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use serde_json::Value;

fn girth(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_girth"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn hand() -> String {
    format!("{}/grippers/franka_hand.urdf", env!("CARGO_MANIFEST_DIR"))
}

/// Runs `girth clear` (two rounds of three objects, seed 4242) with `extra` flags into `out`;
/// returns the JSON it wrote to `out/<stem>.json`.
fn run(out: &Path, stem: &str, extra: &[&str]) -> Value {
    let h = hand();
    let dir = out.to_str().unwrap();
    let mut args = vec![
        "clear",
        "--out",
        dir,
        "--rounds",
        "2",
        "--seed",
        "4242",
        "--objects",
        "3..3",
        "--gripper",
        &h,
    ];
    args.extend_from_slice(extra);
    let (code, _, err) = girth(&args);
    assert_eq!(code, 0, "{err}");
    serde_json::from_str(&std::fs::read_to_string(out.join(format!("{stem}.json"))).unwrap())
        .unwrap()
}

/// The unsharded run, with `--frames`, made once.
fn whole() -> &'static (PathBuf, Value) {
    static RUN: OnceLock<(PathBuf, Value)> = OnceLock::new();
    RUN.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap().keep();
        let v = run(&dir, "clear", &["--frames"]);
        (dir, v)
    })
}

/// The document without its wall-clock times (`ms`, `wall_ms`, `ms_per_attempt_median`).
fn without_timings(v: &Value) -> Value {
    match v {
        Value::Object(m) => Value::Object(
            m.iter()
                .filter(|(k, _)| !matches!(k.as_str(), "ms" | "wall_ms" | "ms_per_attempt_median"))
                .map(|(k, v)| (k.clone(), without_timings(v)))
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.iter().map(without_timings).collect()),
        v => v.clone(),
    }
}

fn keys(v: &Value) -> Vec<&str> {
    let mut k: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    k.sort_unstable();
    k
}

#[test]
fn two_small_rounds_end_to_end() {
    let (dir, v) = whole();
    assert_eq!(keys(v), ["config", "rounds", "summary"]);
    // The girth ranker's pad gates are on unless `--no-pad-gates`.
    assert_eq!(v["config"]["pad_gates"], true);
    let s = &v["summary"];
    assert_eq!(
        keys(s),
        [
            "attempts",
            "declutter_rate",
            "grasp_success_rate",
            "ms_per_attempt_median",
            "objects",
            "rounds",
            "successes"
        ]
    );
    let rounds = v["rounds"].as_array().unwrap();
    assert_eq!(rounds.len(), 2);
    assert_eq!(s["rounds"], 2);
    let (mut objects, mut attempts, mut successes) = (0, 0, 0);
    for (r, round) in rounds.iter().enumerate() {
        let placed = round["objects"].as_u64().unwrap() as usize;
        // Three dropped; one may end outside the box and be left out.
        assert!((1..=3).contains(&placed), "{placed}");
        objects += placed;
        let at = round["attempts"].as_array().unwrap();
        let mut in_bin = placed;
        let mut fails = 0;
        for (a, t) in at.iter().enumerate() {
            for k in ["label", "kind", "score", "hold"] {
                assert!(t.get(k).is_some(), "attempt without {k}: {t}");
            }
            assert!(
                t["label"]
                    .as_str()
                    .unwrap()
                    .starts_with(t["kind"].as_str().unwrap())
            );
            // The bin as the last attempt left it: one fewer after a success, fewer by any
            // object lost over the box's edge.
            assert_eq!(t["in_bin"], in_bin, "round {r} attempt {a}");
            let ok = t["hold"]["success"].as_bool().unwrap();
            assert_eq!(ok, t["hold"]["stage"] == "ok");
            in_bin -= usize::from(ok) + t["lost"].as_u64().unwrap() as usize;
            fails = if ok { 0 } else { fails + 1 };
            successes += usize::from(ok);
            assert!(fails <= 2);
            // The frame of the attempt, with the grasp drawn, at the frame's size.
            let png = dir.join(format!("round_{}/attempt_{}.png", r + 1, a + 1));
            let img = image::open(&png).unwrap();
            assert_eq!(
                (img.width(), img.height()),
                (1280, 720),
                "{}",
                png.display()
            );
        }
        attempts += at.len();
        // Why it stopped agrees with what happened.
        match round["stop"].as_str().unwrap() {
            "empty" => assert_eq!(in_bin, 0),
            "failures" => assert_eq!(fails, 2),
            "no_grasp" => assert!(in_bin > 0 && fails < 2),
            s => panic!("stop {s}"),
        }
    }
    assert_eq!(s["objects"], objects);
    assert_eq!(s["attempts"], attempts);
    assert_eq!(s["successes"], successes);
    if attempts > 0 {
        let rate = s["grasp_success_rate"].as_f64().unwrap();
        assert!((rate - successes as f64 / attempts as f64).abs() < 1e-12);
    }
    let dec = s["declutter_rate"].as_f64().unwrap();
    assert!((dec - successes as f64 / objects as f64).abs() < 1e-12);
    // Seed 4242's second round holds its first object and goes on with the rest: the frame
    // after a removal is rendered from the settled bin, not reused.
    let second = rounds[1]["attempts"].as_array().unwrap();
    assert!(second.len() >= 2 && second[0]["hold"]["success"] == true);
    let a1 = image::open(dir.join("round_2/attempt_1.png"))
        .unwrap()
        .to_rgb8();
    let a2 = image::open(dir.join("round_2/attempt_2.png"))
        .unwrap()
        .to_rgb8();
    let changed = a1.pixels().zip(a2.pixels()).filter(|(p, q)| p != q).count();
    // More than the two frames' noise and drawings: the removed object's pixels (thousands).
    assert!(changed > 5000, "{changed} pixels changed");
    assert!(dir.join("clear.md").is_file());
}

#[test]
fn the_same_seed_gives_the_same_json() {
    let (_, v) = whole();
    let dir = tempfile::tempdir().unwrap();
    let again = run(dir.path(), "clear", &["--jobs", "1"]);
    assert_eq!(without_timings(&again), without_timings(v));
}

#[test]
fn shards_merged_equal_the_unsharded_run() {
    let (_, v) = whole();
    let dir = tempfile::tempdir().unwrap();
    let a = run(dir.path(), "clear-0-of-2", &["--shard", "0/2"]);
    let b = run(dir.path(), "clear-1-of-2", &["--shard", "1/2"]);
    assert_eq!(a["config"]["shard"], "0/2");
    assert_eq!(a["rounds"].as_array().unwrap().len(), 1);
    assert_eq!(b["rounds"].as_array().unwrap().len(), 1);
    let (s0, s1) = (
        dir.path().join("clear-0-of-2.json"),
        dir.path().join("clear-1-of-2.json"),
    );
    let merged = dir.path().join("merged.json");
    // In either order.
    let (code, _, err) = girth(&[
        "clear",
        "merge",
        s1.to_str().unwrap(),
        s0.to_str().unwrap(),
        "--json",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let m: Value = serde_json::from_str(&std::fs::read_to_string(&merged).unwrap()).unwrap();
    assert_eq!(without_timings(&m), without_timings(v));
    // A missing slice, and a shard of another config, are refused.
    let (code, _, err) = girth(&[
        "clear",
        "merge",
        s0.to_str().unwrap(),
        "--json",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("slices 1/2 are missing"), "{err}");
    let mut other = b.clone();
    other["config"]["seed"] = 7.into();
    let o = dir.path().join("other.json");
    std::fs::write(&o, other.to_string()).unwrap();
    let (code, _, err) = girth(&[
        "clear",
        "merge",
        s0.to_str().unwrap(),
        o.to_str().unwrap(),
        "--json",
        "-",
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("different configs") && err.contains("seed"),
        "{err}"
    );
}

#[test]
fn bad_flags_are_clear_errors() {
    let h = hand();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let base = ["clear", "--out", out, "--seed", "1", "--gripper", &h];
    let cases: &[(&[&str], &str)] = &[
        (&["--rounds", "0"], "--rounds 0"),
        (&["--rounds", "1", "--objects", "0..3"], "MIN"),
        (&["--rounds", "1", "--objects", "5..3"], "MIN ≤ MAX"),
        (&["--rounds", "1", "--objects", "70..80"], "60"),
        (&["--rounds", "1", "--budget", "3"], "--ranker exhaustive"),
        (
            &["--rounds", "1", "--ranker", "exhaustive", "--budget", "0"],
            "--budget must be at least 1",
        ),
        (
            &["--rounds", "1", "--ranker", "exhaustive", "--verify"],
            "not --ranker exhaustive",
        ),
        (&["--rounds", "1", "--segmenter", "sam"], "sam"),
        (&["--rounds", "2", "--shard", "2/2"], "0 ≤ i < n"),
        (&["--rounds", "1", "--jobs", "0"], "--jobs"),
        (
            &["--rounds", "1", "--json", "/nonexistent/dir/x.json"],
            "does not exist",
        ),
    ];
    for (extra, want) in cases {
        let mut args: Vec<&str> = base.to_vec();
        args.extend_from_slice(extra);
        let (code, _, err) = girth(&args);
        assert_eq!(code, 2, "{extra:?}: {err}");
        assert!(err.contains(want), "{extra:?}: {err}");
        assert!(!err.contains("panicked"), "{extra:?}: {err}");
    }
    // A missing required flag names it.
    let (code, _, err) = girth(&["clear", "--out", out, "--seed", "1", "--rounds", "1"]);
    assert_eq!(code, 2);
    assert!(err.contains("--gripper"), "{err}");
    // A gripper that is not there names the file.
    let (code, _, err) = girth(&[
        "clear",
        "--out",
        out,
        "--seed",
        "1",
        "--rounds",
        "1",
        "--gripper",
        "/no/such.urdf",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("/no/such.urdf"), "{err}");
}

#[test]
fn the_rgbd_segmenter_segments_the_bin_with_no_prompts() {
    let dir = tempfile::tempdir().unwrap();
    let v = run(
        dir.path(),
        "clear-1-of-2",
        &["--segmenter", "rgbd", "--shard", "1/2"],
    );
    assert_eq!(v["config"]["segmenter"], "rgbd");
    let (_, labels) = whole();
    // The same bin as the labels run's second round, segmented from the depth alone.
    let (r, l) = (&v["rounds"][0], &labels["rounds"][1]);
    assert_eq!(r["seed"], l["seed"]);
    assert_eq!(r["objects"], l["objects"]);
    let first = &r["attempts"][0];
    // Segments that lie on an object (a split object gives two), and at least one planned.
    assert!(first["segmented"].as_u64().unwrap() >= 1, "{first}");
    assert!(first["with_grasp"].as_u64().unwrap() >= 1, "{first}");
}

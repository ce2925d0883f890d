//! `girth eval` and `girth eval merge` run as a user runs them, on a small generated set (three
//! scenes of two to four objects, seed 4242, made once for all the tests here).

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

/// The generated set, made on first use and kept for the test binary's life.
fn dataset() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap().keep();
        let out = dir.to_str().unwrap();
        let (code, _, err) = girth(&[
            "scene",
            "generate",
            "--out",
            out,
            "--scenes",
            "3",
            "--seed",
            "4242",
            "--objects",
            "2..4",
        ]);
        assert_eq!(code, 0, "{err}");
        dir
    })
}

fn hand() -> String {
    format!("{}/grippers/franka_hand.urdf", env!("CARGO_MANIFEST_DIR"))
}

/// Runs `girth eval` on the set with `extra` flags and returns its JSON.
fn eval(extra: &[&str], out: &Path) -> Value {
    let ds = dataset().to_str().unwrap();
    let h = hand();
    let json = out.to_str().unwrap();
    let mut args = vec!["eval", ds, "--gripper", &h, "--json", json];
    args.extend_from_slice(extra);
    let (code, _, err) = girth(&args);
    assert_eq!(code, 0, "{err}");
    serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap()
}

/// The document without what may differ between runs: wall times and how it was run.
fn timings_aside(v: &Value) -> Value {
    match v {
        Value::Object(m) => Value::Object(
            m.iter()
                .filter(|(k, _)| {
                    !matches!(
                        k.as_str(),
                        "ms" | "ms_stages"
                            | "trial_ms"
                            | "ms_per_object_median"
                            | "ms_per_trial_median"
                            | "run"
                    )
                })
                .map(|(k, v)| (k.clone(), timings_aside(v)))
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.iter().map(timings_aside).collect()),
        other => other.clone(),
    }
}

fn truth_files(root: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.to_string_lossy().ends_with("_truth.json") {
                out.push(p);
            }
        }
    }
    out
}

#[test]
fn a_validated_run_reports_every_object_with_the_issues_keys() {
    let tmp = tempfile::tempdir().unwrap();
    let plots = tmp.path().join("plots");
    let v = eval(
        &[
            "--validate",
            "--top-k",
            "2",
            "--jobs",
            "2",
            "--plots",
            plots.to_str().unwrap(),
        ],
        &tmp.path().join("e.json"),
    );
    // Four plots, each drawn on (not a blank page).
    for name in [
        "profiles.png",
        "success_per_kind.png",
        "success_vs_score.png",
        "time_per_stage.png",
    ] {
        let img = image::open(plots.join(name)).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (1200, 800), "{name}");
        let inked = img.pixels().filter(|p| p.0 != [255, 255, 255]).count();
        assert!(inked > 5_000, "{name}: {inked} non-white pixels");
    }
    let s = &v["summary"];
    let keys: Vec<&str> = s.as_object().unwrap().keys().map(String::as_str).collect();
    let mut want = vec![
        "frames",
        "objects",
        "objects_graspable",
        "objects_with_grasp",
        "coverage",
        "top1_success",
        "topk_success",
        "top1_success_of_graspable",
        "objects_held",
        "collision_rejected",
        "iou_median",
        "diameter_rel_err_median",
        "length_rel_err_median",
        "volume_rel_err_median",
        "ms_per_object_median",
        "ms_per_trial_median",
    ];
    want.sort();
    assert_eq!(keys, want);
    // Every truth object is one row; the graspable rule follows the truth.
    let truths: Vec<Value> = truth_files(dataset())
        .iter()
        .map(|p| serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap())
        .collect();
    let n_truth: usize = truths
        .iter()
        .map(|t| t["objects"].as_array().unwrap().len())
        .sum();
    let objs = v["objects"].as_array().unwrap();
    assert_eq!(s["frames"], 3);
    assert_eq!(objs.len(), n_truth);
    assert_eq!(s["objects"], n_truth);
    let max_w = v["config"]["gripper"]["max_width_m"].as_f64().unwrap();
    let mut n_grasps = 0;
    for o in objs {
        for k in [
            "frame",
            "id",
            "kind",
            "label",
            "visible_fraction",
            "graspable",
            "iou",
            "diameter_rel_err",
            "length_rel_err",
            "volume_rel_err",
            "grasps",
            "top1_hold",
            "topk_hold",
            "ms",
        ] {
            assert!(o.get(k).is_some(), "object without {k}: {o}");
        }
        let t = truths
            .iter()
            .flat_map(|t| t["objects"].as_array().unwrap())
            .find(|t| t["label"] == o["label"] && o["frame"].as_str().is_some())
            .unwrap();
        let vis = t["visible_fraction"].as_f64().unwrap();
        let w = o["true_width_m"].as_f64().unwrap();
        assert_eq!(
            o["graspable"].as_bool().unwrap(),
            vis >= 0.5 && w <= max_w,
            "{o}"
        );
        // The label polygons are the generator's instance masks (it checks IoU ≥ 0.999).
        assert!(o["iou"].as_f64().unwrap() > 0.99, "{o}");
        // Trials stop at the first hold; the top-1 held exactly when its trial ended "ok".
        let gs = o["grasps"].as_array().unwrap();
        assert!(gs.len() <= 2);
        // The hand pose is whole: the orientation turns the hand's +z onto `approach`, and the
        // pre-shape fits the grasp's width and the gripper.
        for g in gs {
            let f = |k: &str| -> Vec<f64> {
                let a = g[k]
                    .as_array()
                    .unwrap_or_else(|| panic!("grasp without {k}: {g}"));
                a.iter().map(|x| x.as_f64().unwrap()).collect()
            };
            let (q, a) = (f("quat_xyzw"), f("approach"));
            let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                q[3], q[0], q[1], q[2],
            ));
            let z = q * nalgebra::Vector3::z();
            assert!(
                (z - nalgebra::Vector3::new(a[0], a[1], a[2])).norm() < 1e-6,
                "{g}"
            );
            let open = g["opening_m"].as_f64().unwrap();
            let w = g["width_m"].as_f64().unwrap();
            assert!(open >= w && open <= max_w + 1e-9, "{g}");
            n_grasps += 1;
        }
        if let Some(g) = gs.first() {
            assert_eq!(o["top1_hold"].as_bool().unwrap(), g["hold"] == "ok", "{o}");
            let any = gs.iter().any(|g| g["hold"] == "ok");
            assert_eq!(o["topk_hold"].as_bool().unwrap(), any, "{o}");
        } else {
            assert!(o["top1_hold"].is_null());
        }
    }
    assert!(n_grasps > 0, "no grasp in the whole run: nothing checked");
    // The summary is the objects' counts.
    let pop: Vec<&Value> = objs.iter().filter(|o| o["graspable"] == true).collect();
    let with: Vec<&&Value> = pop
        .iter()
        .filter(|o| !o["grasps"].as_array().unwrap().is_empty())
        .collect();
    let held = with.iter().filter(|o| o["top1_hold"] == true).count();
    assert_eq!(s["objects_graspable"], pop.len());
    assert_eq!(s["objects_with_grasp"], with.len());
    assert_eq!(s["objects_held"], held);
    if !with.is_empty() {
        let f = s["top1_success"].as_f64().unwrap();
        assert!((f - held as f64 / with.len() as f64).abs() < 1e-12);
    }
}

#[test]
fn shards_merged_and_any_thread_count_give_the_same_document() {
    let tmp = tempfile::tempdir().unwrap();
    let p = |n: &str| tmp.path().join(n);
    let common = [
        "--validate",
        "--top-k",
        "2",
        "--ranker",
        "random",
        "--seed",
        "7",
    ];
    fn with<'a>(common: &[&'a str], extra: &[&'a str]) -> Vec<&'a str> {
        [common, extra].concat()
    }
    let one = eval(&with(&common, &["--jobs", "1"]), &p("one.json"));
    let two = eval(&with(&common, &["--jobs", "2"]), &p("two.json"));
    assert_eq!(timings_aside(&one), timings_aside(&two));
    eval(
        &with(&common, &["--shard", "1/2", "--jobs", "2"]),
        &p("s1.json"),
    );
    eval(
        &with(&common, &["--shard", "0/2", "--jobs", "1"]),
        &p("s0.json"),
    );
    let (code, _, err) = girth(&[
        "eval",
        "merge",
        p("s1.json").to_str().unwrap(),
        p("s0.json").to_str().unwrap(),
        "--json",
        p("m.json").to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let merged: Value =
        serde_json::from_str(&std::fs::read_to_string(p("m.json")).unwrap()).unwrap();
    assert_eq!(timings_aside(&merged), timings_aside(&one));
    assert_eq!(merged["run"]["merged"], 2);

    // Refusals: the same slice twice, a missing slice, a shard of another config.
    let s0 = p("s0.json");
    let s0 = s0.to_str().unwrap();
    let merge = |files: &[&str]| {
        let mut a = vec!["eval", "merge"];
        a.extend_from_slice(files);
        let out = p("x.json");
        a.extend_from_slice(&["--json", out.to_str().unwrap()]);
        girth(&a)
    };
    let (code, _, err) = merge(&[s0, s0]);
    assert_eq!(code, 2);
    assert!(err.contains("both slice 0/2"), "{err}");
    let (code, _, err) = merge(&[s0]);
    assert_eq!(code, 2);
    assert!(err.contains("slices 1/2 are missing"), "{err}");
    let mut other: Value =
        serde_json::from_str(&std::fs::read_to_string(p("s1.json")).unwrap()).unwrap();
    other["config"]["top_k"] = 3.into();
    std::fs::write(p("other.json"), other.to_string()).unwrap();
    let (code, _, err) = merge(&[s0, p("other.json").to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(
        err.contains("different configs") && err.contains("top_k: 2 vs 3"),
        "{err}"
    );
    assert!(!p("x.json").exists());
}

/// The pad gates only refuse collision-free grasps (README "Grasps that hold"): every object that
/// gets a grasp with them gets one without them (`--no-pad-gates`), the config says which, and
/// the merge will not mix the two.
#[test]
fn no_pad_gates_keeps_every_object_the_gates_kept_and_the_config_says_so() {
    let tmp = tempfile::tempdir().unwrap();
    let p = |n: &str| tmp.path().join(n);
    let gated = eval(&["--shard", "0/2"], &p("g.json"));
    let open = eval(&["--shard", "0/2", "--no-pad-gates"], &p("o.json"));
    assert_eq!(gated["config"]["pad_gates"], true);
    assert_eq!(open["config"]["pad_gates"], false);
    let with_grasp = |v: &Value| -> Vec<(String, String)> {
        v["objects"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|o| !o["grasps"].as_array().unwrap().is_empty())
            .map(|o| (o["frame"].to_string(), o["label"].to_string()))
            .collect()
    };
    let (g, o) = (with_grasp(&gated), with_grasp(&open));
    assert!(!o.is_empty());
    for k in &g {
        assert!(o.contains(k), "{k:?} has a grasp only with the gates");
    }
    eval(&["--shard", "1/2"], &p("g1.json"));
    let (code, _, err) = girth(&[
        "eval",
        "merge",
        p("o.json").to_str().unwrap(),
        p("g1.json").to_str().unwrap(),
        "--json",
        p("m.json").to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("pad_gates"), "{err}");
}

#[test]
fn the_vgn_protocol_holds_every_grasp_the_issues_protocol_holds_and_the_config_says_so() {
    // VGN's protocol is the issue's up to the end of the lift-and-hold (the same deterministic
    // trial), then stops, with a looser slip limit: a top-1 that survives the tug and shake
    // too must hold under it; the reverse need not be true.
    let tmp = tempfile::tempdir().unwrap();
    let p = |n: &str| tmp.path().join(n);
    let issue = eval(&["--validate"], &p("i.json"));
    let vgn = eval(&["--validate", "--protocol", "vgn"], &p("v.json"));
    let hold = &vgn["config"]["hold"];
    assert_eq!(hold["tug_directions_hand"].as_array().unwrap().len(), 0);
    assert_eq!(hold["shake_s"], 0.0);
    assert_eq!(hold["max_slip_m"], hold["lift_m"]);
    assert!(
        !issue["config"]["hold"]["tug_directions_hand"]
            .as_array()
            .unwrap()
            .is_empty()
    );
    let (io, vo) = (
        issue["objects"].as_array().unwrap(),
        vgn["objects"].as_array().unwrap(),
    );
    assert_eq!(io.len(), vo.len());
    let mut held = 0;
    for (i, v) in io.iter().zip(vo) {
        assert_eq!(i["label"], v["label"]);
        // The same plan: the protocol is only the judge.
        assert_eq!(
            i["grasps"].as_array().unwrap().len(),
            v["grasps"].as_array().unwrap().len()
        );
        if i["top1_hold"] == true {
            held += 1;
            assert_eq!(
                v["top1_hold"], true,
                "held under the issue's protocol only: {v}"
            );
        }
    }
    assert!(held > 0, "no top-1 held: the comparison says nothing");
    let (code, _, err) = girth(&[
        "eval",
        "merge",
        p("v.json").to_str().unwrap(),
        p("i.json").to_str().unwrap(),
        "--json",
        p("m.json").to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("hold"), "{err}");
}

#[test]
fn the_exhaustive_search_stops_at_the_first_hold_within_its_budget() {
    let tmp = tempfile::tempdir().unwrap();
    let v = eval(
        &["--ranker", "exhaustive", "--validate", "--budget", "3"],
        &tmp.path().join("x.json"),
    );
    assert_eq!(v["config"]["ranker"], "exhaustive");
    for o in v["objects"].as_array().unwrap() {
        let gs = o["grasps"].as_array().unwrap();
        assert!(gs.len() <= 3, "{o}");
        let held: Vec<usize> = gs
            .iter()
            .enumerate()
            .filter(|(_, g)| g["hold"] == "ok")
            .map(|(i, _)| i)
            .collect();
        // At most one hold, and it is the last trial.
        assert!(
            held.len() <= 1 && held.iter().all(|&i| i + 1 == gs.len()),
            "{o}"
        );
        assert_eq!(o["top1_hold"].as_bool().unwrap(), held.len() == 1, "{o}");
        // Every trial passed the pre-check the search does itself (open hand free at the grasp
        // and the pre-grasp pose), so none ends as a collision.
        assert!(gs.iter().all(|g| g["hold"] != "collision"), "{o}");
    }
}

#[test]
fn bad_flags_and_inputs_are_named() {
    let h = hand();
    let ds = dataset().to_str().unwrap();
    let (code, _, err) = girth(&["eval", ds, "--gripper", &h, "--shard", "2/2"]);
    assert_eq!(code, 2);
    assert!(err.contains("0 ≤ i < n"), "{err}");
    let (code, _, err) = girth(&["eval", "/nonexistent/set", "--gripper", &h]);
    assert_eq!(code, 2);
    assert!(err.contains("/nonexistent/set"), "{err}");
    let (code, _, err) = girth(&["eval", ds, "--gripper", &h, "--top-k", "0"]);
    assert_eq!(code, 2);
    assert!(err.contains("--top-k"), "{err}");
    let tmp = tempfile::tempdir().unwrap();
    let bad = tmp.path().join("bad.json");
    std::fs::write(&bad, "{\"config\": 1}").unwrap();
    let (code, _, err) = girth(&[
        "eval",
        "merge",
        bad.to_str().unwrap(),
        "--json",
        tmp.path().join("m.json").to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("bad.json"), "{err}");
}

/// Runs `sh -c script` with `env`, `girth` on PATH; panics with its stderr on failure.
fn shell(shell: &str, script: &str, args: &[&str], env: &[(&str, &str)]) {
    let bin = Path::new(env!("CARGO_BIN_EXE_girth")).parent().unwrap();
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let out = Command::new(shell)
        .arg(if shell == "sh" { "-c" } else { "--" })
        .arg(script)
        .args(args)
        .envs(env.iter().copied())
        .env("PATH", path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{script}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn the_slurm_and_kubernetes_examples_shard_and_merge_to_the_unsharded_run() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let tmp = tempfile::tempdir().unwrap();
    let ds = dataset().to_str().unwrap();
    let h = hand();
    // The examples' flags, unsharded.
    let whole = eval(
        &["--validate", "--ranker", "girth", "--seed", "9000"],
        &tmp.path().join("whole.json"),
    );
    let read =
        |p: &Path| -> Value { serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap() };

    // Slurm: the array's tasks and then the merge job, as the scheduler runs them (2 slices).
    let slurm = root.join("examples/eval-slurm.sh");
    let out = tmp.path().join("slurm");
    let out_s = out.to_str().unwrap();
    std::fs::create_dir_all(&out).unwrap();
    for i in ["0", "1"] {
        let env = [
            ("SLURM_ARRAY_TASK_ID", i),
            ("SHARDS", "2"),
            ("DATA", ds),
            ("OUT", out_s),
            ("GRIPPER", h.as_str()),
        ];
        shell("bash", slurm.to_str().unwrap(), &["shard"], &env);
    }
    let env = [("OUT", out_s), ("DATA", ds), ("GRIPPER", h.as_str())];
    shell("bash", slurm.to_str().unwrap(), &["merge"], &env);
    let merged = read(&out.join("eval.json"));
    assert_eq!(merged["config"]["dataset"], whole["config"]["dataset"]);
    assert_eq!(timings_aside(&merged), timings_aside(&whole));

    // Kubernetes: the Indexed Job's command for every index, then the merge Job's, with the
    // volume at a temporary folder and the image's /girth at this repository.
    let text = std::fs::read_to_string(root.join("examples/eval-k8s-job.yaml")).unwrap();
    let docs: Vec<serde_yaml_ng::Value> = serde_yaml_ng::Deserializer::from_str(&text)
        .map(|d| serde::Deserialize::deserialize(d).unwrap())
        .collect();
    assert_eq!(docs.len(), 2);
    let spec = &docs[0]["spec"];
    assert_eq!(spec["completionMode"], "Indexed");
    let container = &spec["template"]["spec"]["containers"][0];
    let shards = container["env"][0]["value"].as_str().unwrap();
    assert_eq!(spec["completions"].as_u64().unwrap().to_string(), shards);
    assert_eq!(spec["parallelism"].as_u64().unwrap().to_string(), shards);
    let data = tmp.path().join("k8s");
    std::fs::create_dir_all(&data).unwrap();
    // The data set at the volume's /data/set.
    std::os::unix::fs::symlink(dataset(), data.join("set")).unwrap();
    let local = |s: &str| {
        s.replace("/data", data.to_str().unwrap())
            .replace("/girth/", &format!("{}/", root.display()))
    };
    let cmd = local(container["args"][0].as_str().unwrap());
    assert!(
        cmd.contains("--shard ${JOB_COMPLETION_INDEX}/${SHARDS}"),
        "{cmd}"
    );
    for i in ["0", "1"] {
        shell(
            "sh",
            &cmd,
            &[],
            &[("JOB_COMPLETION_INDEX", i), ("SHARDS", "2")],
        );
    }
    let merge = &docs[1]["spec"]["template"]["spec"]["containers"][0];
    let cmd = local(merge["args"][0].as_str().unwrap());
    shell("sh", &cmd, &[], &[("SHARDS", "2")]);
    let merged = read(&data.join("results/eval.json"));
    // Only the data set's path differs (the volume's /data/set against the folder itself).
    let mut m = timings_aside(&merged);
    m["config"]["dataset"] = whole["config"]["dataset"].clone();
    assert_eq!(m, timings_aside(&whole));
}

/// Copies `from` into `to`, leaving out every `truth` folder.
fn copy_without_truth(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap();
        if p.is_dir() {
            if name != "truth" {
                copy_without_truth(&p, &to.join(name));
            }
        } else {
            std::fs::copy(&p, to.join(name)).unwrap();
        }
    }
}

#[test]
fn frames_without_truth_are_validated_on_their_measured_solids() {
    let tmp = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let real = tmp.path().join("real");
    copy_without_truth(&root.join("datasets/clubs-style/sample"), &real);
    let h = hand();
    let out = tmp.path().join("r.json");
    let (code, _, err) = girth(&[
        "eval",
        real.to_str().unwrap(),
        "--gripper",
        &h,
        "--validate",
        "--top-k",
        "2",
        "--json",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let objs = v["objects"].as_array().unwrap();
    assert!(!objs.is_empty());
    let mut tried = 0;
    for o in objs {
        // No truth: no population rule, no IoU, no errors.
        assert!(o["graspable"].is_null() && o["iou"].is_null(), "{o}");
        assert!(o["diameter_rel_err"].is_null(), "{o}");
        let gs = o["grasps"].as_array().unwrap();
        if gs.is_empty() {
            assert!(o["top1_hold"].is_null(), "{o}");
        } else {
            tried += 1;
            // Every one of the top k ran, on the measured solid.
            assert!(gs.iter().all(|g| g["hold"].is_string()), "{o}");
            assert_eq!(o["top1_hold"].as_bool().unwrap(), gs[0]["hold"] == "ok");
        }
    }
    assert!(tried > 0, "no object of the sample got a grasp");
}

/// `--segmenter sam` runs Segment Anything over ONNX Runtime from the same prompt as `rgbd` (the
/// point deepest inside each true mask). The repo's tiny SAM 1 export answers a disk around the
/// first positive point, so every object's mask overlaps its truth (IoU > 0) only if the prompt
/// reached the model through the right transform and the mask came back in image coordinates.
#[test]
fn the_sam_segmenter_is_prompted_at_each_objects_deepest_point() {
    let Some(ort) = girth::testing::onnxruntime() else {
        eprintln!("skipped: no ONNX Runtime (scripts/setup-onnxruntime)");
        return;
    };
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/models");
    let (enc, dec) = (
        models.join("sam1_encoder.onnx"),
        models.join("sam1_decoder.onnx"),
    );
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("sam.json");
    let out = Command::new(env!("CARGO_BIN_EXE_girth"))
        .args(["eval", dataset().to_str().unwrap(), "--gripper", &hand()])
        .args(["--segmenter", "sam", "--json", json.to_str().unwrap()])
        .arg("--sam-encoder")
        .arg(&enc)
        .arg("--sam-decoder")
        .arg(&dec)
        .env("ORT_DYLIB_PATH", &ort)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["config"]["segmenter"], "sam");
    let objects = v["objects"].as_array().unwrap();
    assert!(!objects.is_empty());
    for o in objects {
        let iou = o["iou"].as_f64().unwrap_or_else(|| panic!("no IoU: {o}"));
        assert!(iou > 0.0 && iou <= 1.0, "{}: IoU {iou}", o["label"]);
    }
    // The model flags without the SAM segmenter are refused, by name.
    let ds = dataset().to_str().unwrap();
    let h = hand();
    let (code, _, err) = girth(&[
        "eval",
        ds,
        "--gripper",
        &h,
        "--sam-encoder",
        enc.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--sam-encoder needs --segmenter sam"), "{err}");
}

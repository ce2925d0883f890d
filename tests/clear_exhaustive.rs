//! `girth clear --ranker exhaustive`, the reference of what the hand can clear, run as a user
//! runs it: one round of a three-object bin (seed 1), a budget of 5 trials per object, with
//! `--frames` so that every frame the round rendered is on disk in the data set's layout
//! (`bins/round_1/frame_<a>/realsense_d415/`). Its removals are real: after each held attempt
//! the object is gone from the next frame's truth and every other object is still there (or
//! counted lost), so the summary's count adds up against the truth, not against itself.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

/// An object's identity across frames (its label is renumbered after a removal): its kind and
/// the generator's drawn parameters (real numbers drawn per object, so two objects of one bin
/// never share them).
fn identity(o: &Value) -> (String, String) {
    (
        o["kind"].as_str().unwrap().to_string(),
        o["params"].to_string(),
    )
}

/// The truth of frame `a` (1-based) of round 1.
fn frame_truth(dir: &Path, a: usize) -> Option<Value> {
    let t = dir.join(format!("bins/round_1/frame_{a}/realsense_d415/truth"));
    let f = std::fs::read_dir(&t)
        .ok()?
        .map(|e| e.unwrap().path())
        .find(|p| p.to_string_lossy().ends_with("_truth.json"))?;
    Some(serde_json::from_str(&std::fs::read_to_string(f).unwrap()).unwrap())
}

#[test]
fn exhaustive_removals_are_gone_from_the_next_frames_truth() {
    let dir: PathBuf = tempfile::tempdir().unwrap().keep();
    let hand = format!("{}/grippers/franka_hand.urdf", env!("CARGO_MANIFEST_DIR"));
    let out = Command::new(env!("CARGO_BIN_EXE_girth"))
        .args([
            "clear",
            "--out",
            dir.to_str().unwrap(),
            "--rounds",
            "1",
            "--seed",
            "1",
            "--objects",
            "3..3",
            "--gripper",
            &hand,
            "--ranker",
            "exhaustive",
            "--budget",
            "5",
            "--frames",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("clear.json")).unwrap()).unwrap();
    assert_eq!(v["config"]["ranker"], "exhaustive");
    assert_eq!(v["config"]["budget"], 5);
    let round = &v["rounds"][0];
    let attempts = round["attempts"].as_array().unwrap();
    let first = frame_truth(&dir, 1).expect("the first frame");
    // Labels are the first frame's.
    let by_label: std::collections::BTreeMap<String, (String, String)> = first["objects"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| (o["label"].as_str().unwrap().to_string(), identity(o)))
        .collect();
    assert_eq!(by_label.len(), round["objects"].as_u64().unwrap() as usize);
    let mut removed = 0;
    for (a, t) in attempts.iter().enumerate() {
        let now = frame_truth(&dir, a + 1).expect("the attempt's frame");
        let here: Vec<(String, String)> = now["objects"]
            .as_array()
            .unwrap()
            .iter()
            .map(identity)
            .collect();
        // The frame shows the bin the attempt counted.
        assert_eq!(here.len(), t["in_bin"].as_u64().unwrap() as usize);
        let id = &by_label[t["label"].as_str().unwrap()];
        assert!(
            here.contains(id),
            "attempt {}: {id:?} not in its frame",
            a + 1
        );
        // The what-if trials: at least the one reported, at most the budget for each object
        // that had a collision-free pose.
        let trials = t["trials"].as_u64().unwrap();
        assert!(trials >= 1 && trials <= 5 * t["with_grasp"].as_u64().unwrap());
        let lost = t["lost"].as_u64().unwrap() as usize;
        let held = t["hold"]["success"].as_bool().unwrap();
        removed += usize::from(held);
        let left = here.len() - usize::from(held) - lost;
        match frame_truth(&dir, a + 2) {
            Some(next) => {
                let there: Vec<(String, String)> = next["objects"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(identity)
                    .collect();
                assert_eq!(there.len(), left, "attempt {}", a + 1);
                assert_eq!(there.contains(id), !held, "attempt {}: {id:?}", a + 1);
                // Nothing else vanished beyond the lost ones.
                let kept = here.iter().filter(|o| there.contains(o)).count();
                assert_eq!(kept + usize::from(held) + lost, here.len());
            }
            // No frame after the last attempt: the bin emptied, or the failed what-if search
            // ended the round.
            None => {
                assert_eq!(a + 1, attempts.len());
                match round["stop"].as_str().unwrap() {
                    "empty" => assert_eq!(left, 0),
                    "failures" => assert!(!held),
                    s => panic!("stop {s} after attempt {}", a + 1),
                }
            }
        }
    }
    // This bin is one the hand can clear in part at least: the test is not vacuous.
    assert!(removed >= 1, "nothing removed");
    assert_eq!(v["summary"]["successes"], removed);
    let placed = round["objects"].as_f64().unwrap();
    assert_eq!(
        v["summary"]["declutter_rate"].as_f64().unwrap(),
        removed as f64 / placed
    );
}

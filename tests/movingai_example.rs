//! The `movingai` example's output contract: its last line and its `--dump` file, checked the way
//! another tool would read them (the dump's paths go through the independent exact oracle).
#[path = "../crates/formation-core/tests/common/mod.rs"]
mod common;

use formation::io::movingai::{find_scenario_map, load_map, load_scenario};
use formation::nalgebra::Point2;
use std::collections::HashMap;
use std::process::Command;

fn run_example(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO"))
        .args(["run", "--quiet", "--release", "--example", "movingai", "--"])
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "example failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn fields(line: &str) -> HashMap<String, String> {
    line.split_whitespace()
        .skip(1)
        .filter_map(|kv| {
            kv.split_once('=')
                .map(|(k, v)| (k.to_string(), v.to_string()))
        })
        .collect()
}

#[test]
fn last_line_and_dump_follow_the_contract() {
    let scen = common::shared_data().join("movingai/scen/dao/arena.map.scen");
    let dump = std::env::temp_dir().join(format!("formation-dump-{}.jsonl", std::process::id()));
    let stdout = run_example(&[
        scen.to_str().unwrap(),
        "--clearance-m",
        "0.2",
        "--smooth-radius-m",
        "1.5",
        "--dump",
        dump.to_str().unwrap(),
    ]);
    let last = stdout.lines().last().unwrap();
    assert!(
        last.starts_with("movingai scen=arena.map.scen problems=160 solved="),
        "{last}"
    );
    let f = fields(last);
    let keys = [
        "scen",
        "problems",
        "solved",
        "median_us",
        "p95_us",
        "len_ratio_median",
        "len_ratio_max",
        "smoothed",
        "smooth_failed",
        "max_abs_curvature",
        "smooth_len_ratio_median",
        "prepare_ms",
        "bytes_per_cell",
    ];
    let order: Vec<&str> = last
        .split_whitespace()
        .skip(1)
        .map(|kv| kv.split('=').next().unwrap())
        .collect();
    assert_eq!(order, keys, "{last}");
    let solved: usize = f["solved"].parse().unwrap();
    let smoothed: usize = f["smoothed"].parse().unwrap();
    let failed: usize = f["smooth_failed"].parse().unwrap();
    assert_eq!(solved, 160);
    assert_eq!(smoothed + failed, solved);
    assert!(f["max_abs_curvature"].parse::<f64>().unwrap() <= 1.0 / 0.15 + 1e-9);

    let problems = load_scenario(&scen).unwrap();
    let grid = load_map(find_scenario_map(&scen, &problems[0].map).unwrap()).unwrap();
    let text = std::fs::read_to_string(&dump).unwrap();
    std::fs::remove_file(&dump).ok();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 160);
    let pt = |v: &serde_json::Value| Point2::new(v[0].as_f64().unwrap(), v[1].as_f64().unwrap());
    let mut checked = 0;
    for (i, line) in lines.iter().enumerate() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        assert_eq!(v["problem"].as_u64(), Some(i as u64));
        let wps: Vec<Point2<f64>> = v["waypoints"].as_array().unwrap().iter().map(pt).collect();
        assert_eq!(wps.first(), Some(&problems[i].start_point()));
        assert_eq!(wps.last(), Some(&problems[i].goal_point()));
        assert!(
            common::path_is_oracle_free(&grid, &wps, 0.2),
            "problem {i}: way-points collide"
        );
        let pieces = v["pieces"].as_array().unwrap();
        if pieces.is_empty() {
            continue;
        }
        let mut at = wps[0];
        for p in pieces {
            let (start, end) = match p["kind"].as_str().unwrap() {
                "line" => {
                    let (a, b) = (pt(&p["start"]), pt(&p["end"]));
                    assert!(
                        common::oracle_free(&grid, a, b, 0.2),
                        "problem {i}: line collides"
                    );
                    (a, b)
                }
                "arc" => {
                    let c = pt(&p["center"]);
                    let (r, a0, sw) = (
                        p["radius"].as_f64().unwrap(),
                        p["start_angle"].as_f64().unwrap(),
                        p["sweep"].as_f64().unwrap(),
                    );
                    assert!(
                        common::oracle_arc_free(&grid, c, r, a0, sw, 0.2),
                        "problem {i}: arc collides"
                    );
                    let at_angle =
                        |a: f64| c + r * formation::nalgebra::Vector2::new(a.cos(), a.sin());
                    (at_angle(a0), at_angle(a0 + sw))
                }
                k => panic!("unknown piece kind {k}"),
            };
            assert!((start - at).norm() < 1e-9, "problem {i}: gap at {at}");
            at = end;
        }
        assert!(
            (at - wps[wps.len() - 1]).norm() < 1e-9,
            "problem {i}: ends at {at}"
        );
        checked += 1;
    }
    assert_eq!(checked, smoothed);
}

#[test]
fn bad_arguments_are_reported_not_panicked() {
    let out = Command::new(env!("CARGO"))
        .args([
            "run",
            "--quiet",
            "--release",
            "--example",
            "movingai",
            "--",
            "--k",
            "0",
            "x.scen",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("error:") && !err.contains("panicked"), "{err}");
}

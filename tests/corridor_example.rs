//! The `corridor` example's contract: one line per scenario with the documented fields, the SVG
//! figures, and the `--dump` JSON that another tool can check on its own.
use std::collections::HashMap;
use std::process::Command;

fn run(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO"))
        .args(["run", "--quiet", "--release", "--example", "corridor", "--"])
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo runs");
    (
        out.status.success(),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

const KEYS: [&str; 11] = [
    "scenario",
    "robots",
    "shapes",
    "adjusted",
    "contacts",
    "min_obstacle_clearance_m",
    "min_separation_m",
    "limit_violations",
    "duration_s",
    "plan_us",
    "",
];

fn parse(line: &str) -> HashMap<String, String> {
    let mut it = line.split_whitespace();
    assert_eq!(it.next(), Some("corridor"), "{line}");
    let pairs: Vec<(String, String)> = it
        .map(|kv| {
            let (k, v) = kv
                .split_once('=')
                .unwrap_or_else(|| panic!("{kv} in {line}"));
            (k.to_string(), v.to_string())
        })
        .collect();
    let keys: Vec<&str> = pairs.iter().map(|(k, _)| k.as_str()).collect();
    assert_eq!(keys, KEYS[..10], "{line}");
    pairs.into_iter().collect()
}

#[test]
fn paper_scenarios_line_figures_and_dump() {
    let dir = std::env::temp_dir().join(format!("formation-corridor-{}", std::process::id()));
    let dump = dir.join("plans.json");
    std::fs::create_dir_all(&dir).unwrap();
    let (ok, stdout, stderr) = run(&[
        "--out",
        dir.to_str().unwrap(),
        "--dump",
        dump.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 2, "{stdout}");
    let a = parse(lines[0]);
    let b = parse(lines[1]);
    assert_eq!(
        (
            a["scenario"].as_str(),
            a["shapes"].as_str(),
            a["adjusted"].as_str()
        ),
        ("A", "wedge>column>wedge", "R2,R3")
    );
    assert_eq!(
        (
            b["scenario"].as_str(),
            b["shapes"].as_str(),
            b["adjusted"].as_str()
        ),
        ("B", "wedge>narrow>wedge", "R2")
    );
    for f in [&a, &b] {
        assert_eq!(f["robots"], "3");
        assert_eq!(f["contacts"], "0");
        assert_eq!(f["limit_violations"], "0");
        assert!(f["min_obstacle_clearance_m"].parse::<f64>().unwrap() >= 0.05 - 1e-4);
        assert!(f["min_separation_m"].parse::<f64>().unwrap() >= 0.05 - 1e-4);
    }
    for s in ["A", "B"] {
        for fig in ["paths", "snapshots", "x_t", "y_t"] {
            let svg = std::fs::read_to_string(dir.join(format!("scenario_{s}_{fig}.svg"))).unwrap();
            assert!(
                svg.starts_with("<svg") && svg.contains("polyline"),
                "{s} {fig}"
            );
        }
    }
    // The dump: map rows top first, samples at a fixed step; check the robots' discs against the
    // map rows on our own.
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&dump).unwrap()).unwrap();
    let plans = v["plans"].as_array().unwrap();
    assert_eq!(plans.len(), 2);
    for plan in plans {
        let res = plan["map"]["resolution_m"].as_f64().unwrap();
        let rows: Vec<&str> = plan["map"]["rows"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r.as_str().unwrap())
            .collect();
        let (h, w) = (rows.len(), rows[0].len());
        let occupied = |ix: i64, iy: i64| {
            ix < 0
                || iy < 0
                || ix >= w as i64
                || iy >= h as i64
                || rows[h - 1 - iy as usize].as_bytes()[ix as usize] == b'@'
        };
        let robots = plan["robots"].as_array().unwrap();
        assert_eq!(robots.len(), 3);
        for r in robots {
            let radius = r["radius_m"].as_f64().unwrap();
            let samples = r["samples"].as_array().unwrap();
            let dt = samples[1][0].as_f64().unwrap() - samples[0][0].as_f64().unwrap();
            for (k, s) in samples.iter().enumerate() {
                let s: Vec<f64> = s
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect();
                assert_eq!(s.len(), 6);
                assert!((s[0] - k as f64 * dt).abs() < 1e-9);
                // Exact disc-versus-square distance for the squares around the robot.
                let (cx, cy) = (s[1] / res, s[2] / res);
                let rr = radius / res;
                for iy in (cy - rr).floor() as i64 - 1..=(cy + rr).floor() as i64 + 1 {
                    for ix in (cx - rr).floor() as i64 - 1..=(cx + rr).floor() as i64 + 1 {
                        if occupied(ix, iy) {
                            let dx = (ix as f64 - cx).max(0.0).max(cx - ix as f64 - 1.0);
                            let dy = (iy as f64 - cy).max(0.0).max(cy - iy as f64 - 1.0);
                            assert!(
                                dx.hypot(dy) > rr,
                                "{} touches ({ix}, {iy}) at t {}",
                                r["name"],
                                s[0]
                            );
                        }
                    }
                }
            }
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn custom_map_runs_the_same_pipeline() {
    let map = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/movingai/maps/dao/arena.map");
    let dir =
        std::env::temp_dir().join(format!("formation-corridor-custom-{}", std::process::id()));
    let (ok, stdout, stderr) = run(&[
        "--map",
        map.to_str().unwrap(),
        "--start",
        "5.5,10.5,0",
        "--goal",
        "40.5,40.5,1.57",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    let f = parse(stdout.lines().last().unwrap());
    assert_eq!(f["scenario"], "custom");
    assert_eq!(f["contacts"], "0");
    std::fs::remove_dir_all(&dir).ok();
    // Bad input is a clear error, not a panic.
    let (ok, _, stderr) = run(&["--map", map.to_str().unwrap(), "--start", "5.5,10.5"]);
    assert!(
        !ok && stderr.contains("error:") && !stderr.contains("panicked"),
        "{stderr}"
    );
}

//! A small run of the `stress` example (the documented long run is N = 10,000): its last line
//! follows the contract and reports no contact, no limit violation and no panic.
use std::process::Command;

#[test]
fn small_stress_run_is_clean() {
    let out = Command::new(env!("CARGO"))
        .args([
            "run",
            "--quiet",
            "--release",
            "--example",
            "stress",
            "--",
            "--scenarios",
            "400",
            "--seed",
            "7",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo runs");
    let stdout = String::from_utf8(out.stdout).unwrap();
    let last = stdout.lines().last().unwrap_or_default();
    let keys: Vec<&str> = last
        .split_whitespace()
        .skip(1)
        .map(|kv| kv.split('=').next().unwrap())
        .collect();
    assert!(last.starts_with("stress scenarios=400 "), "{last}");
    assert_eq!(
        keys,
        [
            "scenarios",
            "planned",
            "typed_errors",
            "contacts",
            "limit_violations",
            "panics",
            "median_us"
        ]
    );
    let get = |k: &str| -> usize {
        last.split_whitespace()
            .find_map(|kv| kv.strip_prefix(&format!("{k}=")))
            .unwrap()
            .parse()
            .unwrap()
    };
    assert_eq!(get("planned") + get("typed_errors") + get("panics"), 400);
    assert!(get("planned") > 100, "{last}");
    assert_eq!(
        (get("contacts"), get("limit_violations"), get("panics")),
        (0, 0, 0),
        "{last}"
    );
    assert!(out.status.success());
}

/// The `--maps` mode (issue 9) on the shared game maps: routes drawn from real maps, the same last
/// line, every route planned (these are open-space routes of a map class that plans fully), no
/// contact, no limit violation, no panic.
#[test]
fn map_routes_mode_is_clean() {
    let maps =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/movingai/maps/dao");
    let out = Command::new(env!("CARGO"))
        .args([
            "run",
            "--quiet",
            "--release",
            "--example",
            "stress",
            "--",
            "--maps",
        ])
        .arg(&maps)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo runs");
    let stdout = String::from_utf8(out.stdout).unwrap();
    let last = stdout.lines().last().unwrap_or_default();
    assert!(last.starts_with("stress scenarios=12 planned=12 typed_errors=0 contacts=0 limit_violations=0 panics=0 median_us="), "{last}");
    assert!(out.status.success());
}

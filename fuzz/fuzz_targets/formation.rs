//! The formation planner on arbitrary formations and small maps: a typed error, or a plan that the
//! independent rapier replay accepts (no contact, no limit exceeded).
#![no_main]
mod bytes;

use bytes::Bytes;
use formation_core::formation::{plan_formation, Formation, FormationOptions, RobotSpec};
use formation_core::prelude::*;
use formation_core::replay::replay_plan;
use libfuzzer_sys::fuzz_target;
use nalgebra::Point2;

fuzz_target!(|data: &[u8]| {
    let mut b = Bytes(data);
    let (w, h) = (60 + b.u8() as usize % 60, 40 + b.u8() as usize % 40);
    let res = 0.05;
    let mut cells = vec![false; w * h];
    for _ in 0..b.u8() % 6 {
        let (x, y) = (15 + b.u8() as usize % (w - 30), b.u8() as usize % h);
        let (bw, bh) = (1 + b.u8() as usize % 12, 1 + b.u8() as usize % 12);
        for iy in y..(y + bh).min(h) {
            for ix in x..(x + bw).min(w) {
                cells[iy * w + ix] = true;
            }
        }
    }
    let grid = OccupancyGrid::new(w, h, res, Point2::origin(), &cells).expect("valid");
    let n = 1 + b.u8() as usize % 4;
    let robots: Vec<RobotSpec> = (0..n)
        .map(|i| RobotSpec {
            name: format!("R{}", i + 1),
            p_m: if i == 0 { 0.0 } else { b.wild(-1.0, 0.2) },
            q_m: if i == 0 { 0.0 } else { b.wild(-0.8, 0.8) },
            radius_m: b.wild(0.03, 0.15),
            limits: SpeedLimits {
                v_max_mps: b.wild(0.1, 1.0),
                omega_max_radps: b.wild(0.3, 3.0),
                a_max_mps2: b.wild(0.1, 1.0),
            },
            priority: b.u8() as u32 % 4,
        })
        .collect();
    let Ok(f) = Formation::new(robots, "fuzz") else {
        return;
    };
    let (wm, hm) = (w as f64 * res, h as f64 * res);
    let start = Pose::new(b.unit(0.3, 0.7), b.unit(0.3, hm - 0.3), b.unit(-0.5, 0.5));
    let goal = Pose::new(
        wm - b.unit(0.3, 0.7),
        b.unit(0.3, hm - 0.3),
        b.unit(-0.5, 0.5),
    );
    let map = ObstacleMap::new(&grid);
    let Ok(plan) = plan_formation(&map, &f, start, goal, &FormationOptions::default()) else {
        return;
    };
    let report = replay_plan(&grid, &f, &plan);
    assert!(
        report.contacts.is_empty(),
        "contacts: {:?}",
        &report.contacts[..report.contacts.len().min(3)]
    );
    assert_eq!(report.limit_violations, 0, "{:?}", report.robots);
});

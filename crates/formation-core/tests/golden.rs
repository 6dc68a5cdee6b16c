//! Determinism digests: the length and an FNV-1a hash of the serialized output of the paper's
//! scenarios and of a few Moving AI problems, pinned. A change of behaviour shows here first; if
//! the change is intended, update the digests in the same commit and say why.
//!
//! The digests cover f64 bits, so they hold for one platform's libm (x86_64 Linux here).
mod common;
use common::shared_data;
use formation_core::formation::plan_formation;
use formation_core::io::movingai::{find_scenario_map, load_map, load_scenario};
use formation_core::prelude::*;
use formation_core::scenarios::{paper_scenario, PaperScenario};

fn fnv1a(values: impl IntoIterator<Item = f64>) -> (usize, u64) {
    let (mut n, mut h) = (0usize, 0xcbf29ce484222325u64);
    for v in values {
        for b in v.to_bits().to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x100000001b3);
        }
        n += 1;
    }
    (n, h)
}

fn scenario_digest(which: PaperScenario) -> (usize, u64) {
    let s = paper_scenario(which);
    let plan = plan_formation(
        &ObstacleMap::new(&s.grid),
        &s.formation,
        s.start,
        s.goal,
        &s.options,
    )
    .unwrap();
    fnv1a(plan.samples.iter().flatten().flat_map(|x| {
        let st = x.state;
        [
            x.t_s,
            st.position.x,
            st.position.y,
            st.heading_rad,
            st.v_mps,
            st.omega_radps,
        ]
    }))
}

fn movingai_digest(rel: &str, count: usize) -> (usize, u64) {
    let scen = shared_data().join("movingai/scen").join(rel);
    let problems = load_scenario(&scen).unwrap();
    let grid = load_map(find_scenario_map(&scen, &problems[0].map).unwrap()).unwrap();
    let map = ObstacleMap::new(&grid);
    let mut ws = PlanWorkspace::new(grid.width(), grid.height()).unwrap();
    let mut values = Vec::new();
    let step = problems.len() / count;
    for p in problems.iter().step_by(step).take(count) {
        let (s, g) = (p.start_point(), p.goal_point());
        if s == g {
            continue;
        }
        let h = (g.y - s.y).atan2(g.x - s.x);
        let start = Pose {
            position: s,
            heading_rad: h,
        };
        let goal = Pose {
            position: g,
            heading_rad: h,
        };
        match plan_reference(&mut ws, &map, start, goal, &PlanOptions::default()) {
            Ok(stats) => {
                values.extend(ws.waypoints().iter().flat_map(|w| [w.x, w.y]));
                values.push(stats.length_m);
                values.push(stats.duration_s);
            }
            Err(_) => values.push(f64::NAN),
        }
    }
    fnv1a(values)
}

#[test]
fn paper_scenarios_are_pinned() {
    assert_eq!(scenario_digest(PaperScenario::A), GOLDEN_A);
    assert_eq!(scenario_digest(PaperScenario::B), GOLDEN_B);
}

#[test]
fn movingai_problems_are_pinned() {
    assert_eq!(movingai_digest("dao/den312d.map.scen", 12), GOLDEN_DEN312D);
    assert_eq!(
        movingai_digest("street/Berlin_0_256.map.scen", 12),
        GOLDEN_BERLIN_256
    );
}

#[test]
fn digests_repeat_within_a_run() {
    assert_eq!(
        scenario_digest(PaperScenario::A),
        scenario_digest(PaperScenario::A)
    );
}

// Updated when exact touches at the clearance became blocked (fuzz finding planner/crash-fe74b2bc)
// and scenario B's wall moved to y = 3.4 m so its narrowed level is not an exact touch.
// Scenarios A and B updated when continuous-curvature smoothing became the formations' default
// (issue 9); their shapes and adjusted robots are unchanged (tests/formation.rs, corridor). The two
// Moving AI digests were updated when the default search became jump point search with corner
// tightening (issue 10): different, shorter way-points. Scenario A updated when formations searched
// their reference with the default (jump) search and re-spacing got a derived allowance (issue 9,
// branch issue9-routes): R3's drop-back is shallower; shapes and adjusted robots unchanged.
// den312d updated again when the default became `Children::Auto` (the subgoal graph with landmark
// bounds there; Berlin keeps the jump search): another octile-optimal cell path; and Berlin when the
// jump search pruned its straight successors to the forced ones and the string pulling learned to
// leave a run of the jump path anywhere along it (fewer way-points). A and B again when the speed
// caps became exact bounds (interval arithmetic, no sampling): A's plan is 0.6 s longer.
// den312d again when graphs with the distance table read their path down the table instead of
// searching (issue 10: another octile-optimal cell path, one way-point fewer in the 12 plans;
// the bench's 50 problems there 0.05 % shorter in total).
const GOLDEN_A: (usize, u64) = (8712, 468608160464742730);
const GOLDEN_B: (usize, u64) = (7794, 15899453366793832939);
const GOLDEN_DEN312D: (usize, u64) = (158, 11613872679579790624);
const GOLDEN_BERLIN_256: (usize, u64) = (142, 1552358417191798863);

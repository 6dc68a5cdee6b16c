//! Criterion benchmark `smoothing`: the Case-1 and CSC primitives against the `dubins_paths` crate
//! on the same 100,000 random queries, and plan-and-smooth against the search alone on the
//! 512-size maps, all in the same run.
//!
//! ```text
//! cargo bench --bench smoothing
//! ```

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dubins_paths::f64::{DubinsPath, PosRot};
use dubins_paths::PathType;
use formation::io::movingai::{find_scenario_map, load_map, load_scenario};
use formation::prelude::*;
use formation::smooth::{case1_shortest, csc_lengths, csc_shortest};
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

const QUERIES: usize = 100_000;

struct Query {
    a: Pose,
    b: Pose,
    r: f64,
}

fn queries() -> Vec<Query> {
    // SplitMix64, so both peers see the same inputs every run.
    let mut state = 2026u64;
    let mut unit = move || {
        state = state.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..QUERIES)
        .map(|_| {
            let mut pose = || {
                Pose::new(
                    unit() * 40.0 - 20.0,
                    unit() * 40.0 - 20.0,
                    (unit() * 2.0 - 1.0) * std::f64::consts::PI,
                )
            };
            let (a, b) = (pose(), pose());
            Query {
                a,
                b,
                r: 0.2 + unit() * 5.0,
            }
        })
        .collect()
}

fn shortest_csc_ours(q: &Query) -> f64 {
    csc_lengths(q.a, q.b, q.r)
        .iter()
        .flatten()
        .fold(f64::INFINITY, |a, &b| a.min(b))
}

fn shortest_csc_dubins_paths(q: &Query) -> f64 {
    let p = |x: &Pose| PosRot::from_floats(x.position.x, x.position.y, x.heading_rad);
    DubinsPath::shortest_in(
        p(&q.a),
        p(&q.b),
        q.r,
        &[PathType::LSL, PathType::RSR, PathType::LSR, PathType::RSL],
    )
    .map(|d| d.length())
    .unwrap_or(f64::INFINITY)
}

fn bench_primitives(c: &mut Criterion) {
    let qs = queries();
    let mut g = c.benchmark_group("primitives");
    g.throughput(Throughput::Elements(QUERIES as u64));
    g.sample_size(20);
    g.measurement_time(Duration::from_secs(4));
    g.bench_function("csc_shortest/formation", |b| {
        b.iter(|| qs.iter().map(shortest_csc_ours).sum::<f64>())
    });
    g.bench_function("csc_shortest/dubins_paths", |b| {
        b.iter(|| qs.iter().map(shortest_csc_dubins_paths).sum::<f64>())
    });
    g.bench_function("csc_shortest_built/formation", |b| {
        b.iter(|| {
            qs.iter()
                .filter_map(|q| csc_shortest(q.a, q.b, q.r))
                .map(|p| p.length_m())
                .sum::<f64>()
        })
    });
    g.bench_function("case1_shortest/formation", |b| {
        b.iter(|| {
            qs.iter()
                .filter_map(|q| case1_shortest(q.a, q.r, q.b.position))
                .map(|p| p.length_m())
                .sum::<f64>()
        })
    });
    g.finish();
}

fn bench_plan(c: &mut Criterion) {
    let search_opts = SearchOptions {
        children: Children::Compass,
        k: 8,
        ..SearchOptions::default()
    };
    let opts = PlanOptions {
        search: search_opts,
        smooth: SmoothOptions {
            turning_radius_m: 2.0,
            min_turning_radius_m: 0.2,
            ..SmoothOptions::default()
        },
        ..PlanOptions::default()
    };
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/movingai/scen");
    for rel in [
        "street/Berlin_0_512.map.scen",
        "room/32room_000.map.scen",
        "random/random512-10-0.map.scen",
    ] {
        let scen = root.join(rel);
        let all = load_scenario(&scen).unwrap();
        let last = all.iter().map(|p| p.bucket).max().unwrap();
        let ps: Vec<_> = all.into_iter().filter(|p| p.bucket == last).collect();
        let grid = load_map(find_scenario_map(&scen, &ps[0].map).unwrap()).unwrap();
        let map = ObstacleMap::new(&grid);
        let mut ws = PlanWorkspace::new(grid.width(), grid.height()).unwrap();
        let poses: Vec<(Pose, Pose)> = ps
            .iter()
            .map(|p| {
                let (s, g) = (p.start_point(), p.goal_point());
                let h = (g.y - s.y).atan2(g.x - s.x);
                (
                    Pose {
                        position: s,
                        heading_rad: h,
                    },
                    Pose {
                        position: g,
                        heading_rad: h,
                    },
                )
            })
            .collect();
        let planned = poses
            .iter()
            .filter(|(s, g)| plan_reference(&mut ws, &map, *s, *g, &opts).is_ok())
            .count();
        let name = Path::new(rel)
            .file_name()
            .unwrap()
            .to_string_lossy()
            .replace(".map.scen", "");
        println!("PLAN map={name} planned={planned}/{}", poses.len());
        let mut g = c.benchmark_group(format!("plan/{name}"));
        g.throughput(Throughput::Elements(poses.len() as u64));
        g.sample_size(10);
        g.measurement_time(Duration::from_secs(3));
        g.bench_function("search_only", |b| {
            b.iter(|| {
                for (s, goal) in &poses {
                    let o = SearchOptions {
                        start_heading_rad: Some(s.heading_rad),
                        ..search_opts
                    };
                    black_box(search(&mut ws.search, &map, s.position, goal.position, &o).ok());
                }
            })
        });
        g.bench_function("plan_and_smooth", |b| {
            b.iter(|| {
                for (s, goal) in &poses {
                    black_box(plan_reference(&mut ws, &map, *s, *goal, &opts).ok());
                }
            })
        });
        g.finish();
    }
}

criterion_group!(benches, bench_primitives, bench_plan);
criterion_main!(benches);

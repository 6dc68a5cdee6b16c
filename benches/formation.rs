//! Criterion benchmark `formation`: the corridor pipeline (reference plan, smoothing, reshaping,
//! three robots sampled) and its rapier replay, for the paper's two scenarios.
//!
//! ```text
//! cargo bench --bench formation
//! ```

use criterion::{criterion_group, criterion_main, Criterion};
use formation::formation::plan_formation;
use formation::obstacles::ObstacleMap;
use formation::replay::{replay, robots_from_plan};
use formation::scenarios::{paper_scenario, PaperScenario};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    for which in [PaperScenario::A, PaperScenario::B] {
        let s = paper_scenario(which);
        let map = ObstacleMap::new(&s.grid);
        let mut g = c.benchmark_group(format!("corridor/{}", s.name));
        g.sample_size(20);
        g.bench_function("plan", |b| {
            b.iter(|| {
                black_box(plan_formation(&map, &s.formation, s.start, s.goal, &s.options).unwrap())
            })
        });
        let plan = plan_formation(&map, &s.formation, s.start, s.goal, &s.options).unwrap();
        let robots = robots_from_plan(&s.formation, &plan);
        println!(
            "REPLAY scenario={} samples_per_robot={}",
            s.name,
            robots[0].poses.len()
        );
        g.bench_function("replay", |b| b.iter(|| black_box(replay(&s.grid, &robots))));
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);

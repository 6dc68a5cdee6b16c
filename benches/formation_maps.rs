//! Criterion benchmark `formation_maps` (issue 9): a 3-robot wedge (radius 0.15 m, spacing 0.6 m)
//! on open-space routes of shared Moving AI maps (two street maps, a room, a game and a random
//! map; the target is on the 512 x 512 ones), the whole formation plan in a reused
//! `FormationWorkspace` side by side with the search alone (loose A* and Algorithm 1 at the same
//! clearance) on the same route; `formation_stage` times both back to back in each iteration and
//! counts the difference (the formation stage, everything after the search).
//!
//! ```text
//! cargo bench --bench formation_maps
//! ```

use criterion::{criterion_group, criterion_main, Criterion};
use formation::formation::{plan_formation_in, Formation, FormationWorkspace, Shape};
use formation::io::load_map;
use formation::obstacles::ObstacleMap;
use formation::scenarios::{
    open_space_routes, paper_limits, paper_scenario, PaperScenario, OPEN_SPACE_M,
};
use formation::search::{search, SearchOptions, SearchWorkspace};
use std::hint::black_box;
use std::time::{Duration, Instant};

fn bench(c: &mut Criterion) {
    let root =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/movingai/maps");
    let formation = Formation::preset(Shape::Wedge, 3, 0.6, 0.15, paper_limits()).unwrap();
    let opts = paper_scenario(PaperScenario::A).options;
    for name in [
        "street/Berlin_0_256.map",
        "street/Berlin_0_512.map",
        "room/32room_000.map",
        "dao/den312d.map",
        "random/random512-10-0.map",
    ] {
        let grid = load_map(root.join(name)).unwrap();
        let map = ObstacleMap::new(&grid);
        let side = grid.width().max(grid.height()) as f64 * grid.resolution_m();
        let mut fws = FormationWorkspace::new(grid.width(), grid.height()).unwrap();
        let mut sws = SearchWorkspace::new(grid.width(), grid.height()).unwrap();
        let routes: Vec<_> = open_space_routes(&map, 8, 9, side / 4.0, OPEN_SPACE_M)
            .into_iter()
            .filter(|(a, b)| plan_formation_in(&mut fws, &map, &formation, *a, *b, &opts).is_ok())
            .take(2)
            .collect();
        let mut g = c.benchmark_group(format!("formation_maps/{}", name.replace('/', "_")));
        g.sample_size(10);
        for (k, (a, b)) in routes.iter().enumerate() {
            // The search the formation plan runs: the reference robot's clearance plus margins.
            let search_opts = SearchOptions {
                clearance_m: 0.15 + opts.margin_m + 0.005 + opts.extra_search_margin_m,
                start_heading_rad: Some(a.heading_rad),
                ..opts.reference.search
            };
            g.bench_function(format!("route{k}/search_only"), |bch| {
                bch.iter(|| {
                    search(&mut sws, &map, a.position, b.position, &search_opts).unwrap();
                    black_box(sws.reduce_path(&map, search_opts.clearance_m).unwrap())
                })
            });
            g.bench_function(format!("route{k}/plan_formation"), |bch| {
                bch.iter(|| {
                    black_box(plan_formation_in(&mut fws, &map, &formation, *a, *b, &opts).unwrap())
                })
            });
            // The formation stage itself: each iteration times the search alone and then the
            // whole plan back to back (the same machine state for both) and counts the
            // difference, so a load change between the two benchmarks above does not show here.
            g.bench_function(format!("route{k}/formation_stage"), |bch| {
                bch.iter_custom(|iters| {
                    let (mut searching, mut planning) = (Duration::ZERO, Duration::ZERO);
                    for _ in 0..iters {
                        let t0 = Instant::now();
                        search(&mut sws, &map, a.position, b.position, &search_opts).unwrap();
                        black_box(sws.reduce_path(&map, search_opts.clearance_m).unwrap());
                        let t1 = Instant::now();
                        black_box(
                            plan_formation_in(&mut fws, &map, &formation, *a, *b, &opts).unwrap(),
                        );
                        planning += t1.elapsed();
                        searching += t1 - t0;
                    }
                    // Under heavy load a search alone can take longer than the whole plan's
                    // (which includes one): keep criterion's measurement positive.
                    planning
                        .saturating_sub(searching)
                        .max(Duration::from_nanos(iters))
                })
            });
        }
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);

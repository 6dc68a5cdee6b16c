//! Criterion benchmark `formation_maps` (issue 9): a 3-robot wedge (radius 0.15 m, spacing 0.6 m)
//! on open-space routes of shared Moving AI maps, the whole formation plan in a reused
//! `FormationWorkspace` side by side with the search alone (loose A* and Algorithm 1 at the same
//! clearance) on the same route; the formation stage is the difference.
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

fn bench(c: &mut Criterion) {
    let root =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/movingai/maps");
    let formation = Formation::preset(Shape::Wedge, 3, 0.6, 0.15, paper_limits()).unwrap();
    let opts = paper_scenario(PaperScenario::A).options;
    for name in [
        "street/Berlin_0_256.map",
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
        }
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);

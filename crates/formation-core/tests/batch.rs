//! Batches (`formation_core::batch`) are bit-for-bit the one-by-one calls, in input order, with
//! each route's error kept with its route, whatever the thread count.
mod common;
use formation_core::batch::Query;
use formation_core::prelude::*;
use nalgebra::Point2;

/// The Berlin street map and its first `n` open-space routes (no blocked cell within 2.5 m of the
/// start or the goal), Moving AI cells of 1 m, y up.
fn berlin_routes(n: usize) -> (ObstacleMap, Vec<Query>) {
    let data = common::shared_data().join("movingai");
    let grid = load_map(data.join("maps/street/Berlin_0_512.map")).unwrap();
    let map = ObstacleMap::new(&grid);
    let h = grid.height() as f64;
    let scen = std::fs::read_to_string(data.join("scen/street/Berlin_0_512.map.scen")).unwrap();
    let mut routes = Vec::new();
    for line in scen.lines().skip(1) {
        let f: Vec<&str> = line.split('\t').collect();
        let num = |i: usize| f[i].parse::<f64>().unwrap();
        let bucket = num(0);
        // Buckets 10-40: routes of 40-160 m, a few milliseconds each.
        if !(10.0..=40.0).contains(&bucket) {
            continue;
        }
        let s = Point2::new(num(4) + 0.5, h - 1.0 - num(5) + 0.5);
        let g = Point2::new(num(6) + 0.5, h - 1.0 - num(7) + 0.5);
        if map.point_is_free(s, 2.5) && map.point_is_free(g, 2.5) {
            routes.push((s, g));
        }
        if routes.len() == n {
            break;
        }
    }
    assert_eq!(routes.len(), n, "not enough open-space routes");
    (map, routes)
}

fn poses(routes: &[Query]) -> Vec<(Pose, Pose)> {
    routes
        .iter()
        .map(|&(s, g)| {
            let heading = (g.y - s.y).atan2(g.x - s.x);
            (Pose::new(s.x, s.y, heading), Pose::new(g.x, g.y, heading))
        })
        .collect()
}

fn sample_bits(plan: &FormationPlan) -> Vec<u64> {
    plan.samples
        .iter()
        .flatten()
        .flat_map(|s| {
            let st = s.state;
            [
                s.t_s,
                st.position.x,
                st.position.y,
                st.heading_rad,
                st.v_mps,
                st.omega_radps,
                st.p_m,
                st.q_m,
            ]
        })
        .map(f64::to_bits)
        .collect()
}

fn fast_options() -> FormationOptions {
    let mut opts = FormationOptions::default();
    opts.reference.search.k = 8;
    opts.reference.search.children = Children::Compass;
    opts
}

#[test]
fn plan_batch_is_the_loop_bit_for_bit_with_errors_in_place() {
    let (map, routes) = berlin_routes(10);
    let mut routes = poses(&routes);
    // Two routes that must fail, in the middle: a start outside the map, a goal in a wall.
    routes.insert(3, (Pose::new(-5.0, 3.0, 0.0), routes[0].1));
    let wall = (0..512)
        .flat_map(|y| (0..512).map(move |x| (x, y)))
        .find(|&(x, y)| map.cell_clearance_m(x, y) == 0.0)
        .unwrap();
    let in_wall = Pose::new(wall.0 as f64 + 0.5, wall.1 as f64 + 0.5, 0.0);
    routes.insert(7, (routes[0].0, in_wall));
    let formation = Formation::preset(
        Shape::Wedge,
        3,
        0.6,
        0.15,
        SpeedLimits {
            v_max_mps: 0.5,
            omega_max_radps: 1.5,
            a_max_mps2: 0.5,
        },
    )
    .unwrap();
    let opts = fast_options();
    let one_by_one: Vec<_> = routes
        .iter()
        .map(|&(s, g)| plan_formation(&map, &formation, s, g, &opts))
        .collect();
    assert!(matches!(one_by_one[3], Err(PlanError::OutsideMap { .. })));
    assert!(one_by_one[7].is_err(), "a goal in a wall planned");
    let planned = one_by_one.iter().filter(|r| r.is_ok()).count();
    assert!(planned >= 8, "only {planned} of 12 routes planned");
    for threads in [1, 2, 3] {
        let batch = plan_batch(&map, &formation, &routes, &opts, threads).unwrap();
        assert_eq!(batch.len(), routes.len());
        for (i, (b, o)) in batch.iter().zip(&one_by_one).enumerate() {
            match (b, o) {
                (Ok(b), Ok(o)) => {
                    assert_eq!(
                        sample_bits(b),
                        sample_bits(o),
                        "route {i}, {threads} threads"
                    );
                    assert_eq!((&b.shapes, &b.adjusted), (&o.shapes, &o.adjusted));
                }
                (Err(b), Err(o)) => assert_eq!(b, o, "route {i}"),
                _ => panic!("route {i}, {threads} threads: {b:?} vs {o:?}"),
            }
        }
    }
}

#[test]
fn search_batch_is_the_loop_bit_for_bit() {
    let (map, mut queries) = berlin_routes(24);
    queries.insert(5, (Point2::new(1.0e3, 1.0), Point2::new(2.0, 2.0)));
    let opts = SearchOptions {
        k: 8,
        children: Children::Compass,
        clearance_m: 0.4,
        ..SearchOptions::default()
    };
    let g = map.grid();
    let mut ws = SearchWorkspace::new(g.width(), g.height()).unwrap();
    let one_by_one: Vec<Result<SearchResult, PlanError>> = queries
        .iter()
        .map(|&(s, goal)| {
            let stats = search(&mut ws, &map, s, goal, &opts)?;
            ws.reduce_path(&map, opts.clearance_m)?;
            Ok(SearchResult {
                path: ws.path().to_vec(),
                stats,
            })
        })
        .collect();
    assert!(matches!(one_by_one[5], Err(PlanError::OutsideMap { .. })));
    for threads in [1, 2] {
        let batch = search_batch(&map, &queries, &opts, true, threads).unwrap();
        assert_eq!(batch.len(), queries.len());
        for (i, (b, o)) in batch.iter().zip(&one_by_one).enumerate() {
            match (b, o) {
                (Ok(b), Ok(o)) => {
                    let bits = |p: &[Point2<f64>]| -> Vec<u64> {
                        p.iter()
                            .flat_map(|q| [q.x.to_bits(), q.y.to_bits()])
                            .collect()
                    };
                    assert_eq!(bits(&b.path), bits(&o.path), "query {i}");
                    assert_eq!(b.stats, o.stats, "query {i}");
                }
                (Err(b), Err(o)) => assert_eq!(b, o, "query {i}"),
                _ => panic!("query {i}: {b:?} vs {o:?}"),
            }
        }
    }
}

#[test]
fn zero_threads_is_a_typed_error() {
    let (map, routes) = berlin_routes(1);
    let err = search_batch(&map, &routes, &SearchOptions::default(), false, 0).unwrap_err();
    assert!(matches!(err, PlanError::BatchThreads { threads: 0, .. }));
    assert!(err.to_string().contains("at least 1"), "{err}");
}

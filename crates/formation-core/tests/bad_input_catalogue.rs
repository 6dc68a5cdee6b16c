//! One test per row of `docs/bad-inputs.md`: the Rust side. The table is read from the file, so a
//! row without a case here, or a case whose kind or message disagrees with its row, fails.
use formation_core::formation::{plan_formation, Formation, RobotSpec, Shape};
use formation_core::prelude::*;
use formation_core::scenarios::{paper_limits, paper_scenario, PaperScenario};
use formation_core::smooth::smooth_waypoints;
use nalgebra::Point2;
use std::path::PathBuf;

fn open_map() -> (ObstacleMap, SearchWorkspace) {
    let grid = OccupancyGrid::new(30, 20, 0.1, Point2::origin(), &[false; 600]).unwrap();
    (
        ObstacleMap::new(&grid),
        SearchWorkspace::new(30, 20).unwrap(),
    )
}

fn search_err(opts: SearchOptions, s: (f64, f64), g: (f64, f64)) -> PlanError {
    let (map, mut ws) = open_map();
    search(
        &mut ws,
        &map,
        Point2::new(s.0, s.1),
        Point2::new(g.0, g.1),
        &opts,
    )
    .unwrap_err()
}

fn plan_err(opts: PlanOptions) -> PlanError {
    let (map, _) = open_map();
    let mut ws = PlanWorkspace::new(30, 20).unwrap();
    plan_reference(
        &mut ws,
        &map,
        Pose::new(0.5, 0.5, 0.0),
        Pose::new(2.5, 1.5, 0.0),
        &opts,
    )
    .unwrap_err()
}

fn temp_file(name: &str, contents: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("formation-catalogue-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, contents).unwrap();
    p
}

const YAML: &str = "resolution: 0.05\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";

fn case(id: &str) -> Option<PlanError> {
    let lim = paper_limits();
    let d = SearchOptions::default;
    Some(match id {
        "grid-empty" => OccupancyGrid::new(0, 5, 1.0, Point2::origin(), &[]).unwrap_err(),
        "grid-length" => OccupancyGrid::new(3, 2, 1.0, Point2::origin(), &[false; 5]).unwrap_err(),
        "grid-too-large" => {
            OccupancyGrid::new(16384, 8192, 1.0, Point2::origin(), &[]).unwrap_err()
        }
        "grid-resolution-zero" => {
            OccupancyGrid::new(1, 1, 0.0, Point2::origin(), &[false]).unwrap_err()
        }
        "grid-resolution-nan" => {
            OccupancyGrid::new(1, 1, f64::NAN, Point2::origin(), &[false]).unwrap_err()
        }
        "grid-origin-inf" => {
            OccupancyGrid::new(1, 1, 1.0, Point2::new(f64::INFINITY, 0.0), &[false]).unwrap_err()
        }
        "search-k-zero" => search_err(SearchOptions { k: 0, ..d() }, (0.5, 0.5), (2.5, 1.5)),
        "search-k-large" => search_err(SearchOptions { k: 100_000, ..d() }, (0.5, 0.5), (2.5, 1.5)),
        "search-clearance-negative" => search_err(
            SearchOptions {
                clearance_m: -1.0,
                ..d()
            },
            (0.5, 0.5),
            (2.5, 1.5),
        ),
        "search-weight-nan" => search_err(
            SearchOptions {
                heuristic_weight: f64::NAN,
                ..d()
            },
            (0.5, 0.5),
            (2.5, 1.5),
        ),
        "search-radius-zero" => search_err(
            SearchOptions {
                heuristic: Heuristic::Case1 {
                    turning_radius_m: 0.0,
                },
                ..d()
            },
            (0.5, 0.5),
            (2.5, 1.5),
        ),
        "start-outside" => search_err(d(), (-0.5, 0.5), (2.5, 1.5)),
        "goal-nan" => search_err(d(), (0.5, 0.5), (f64::NAN, 1.5)),
        "start-occupied" | "goal-too-close" | "no-path" => {
            let mut cells = vec![false; 600];
            for iy in 0..20 {
                cells[iy * 30 + 15] = true;
            }
            let grid = OccupancyGrid::new(30, 20, 0.1, Point2::origin(), &cells).unwrap();
            let map = ObstacleMap::new(&grid);
            let mut ws = SearchWorkspace::new(30, 20).unwrap();
            let (s, g, c) = match id {
                "start-occupied" => ((1.55, 0.55), (0.5, 0.5), 0.0),
                "goal-too-close" => ((0.5, 0.5), (1.42, 0.5), 0.1),
                _ => ((0.5, 0.5), (2.5, 1.5), 0.0),
            };
            let opts = SearchOptions {
                clearance_m: c,
                ..d()
            };
            search(
                &mut ws,
                &map,
                Point2::new(s.0, s.1),
                Point2::new(g.0, g.1),
                &opts,
            )
            .unwrap_err()
        }
        "budget" => search_err(
            SearchOptions {
                max_expansions: 1,
                ..SearchOptions::exact_8_connected()
            },
            (0.5, 0.5),
            (2.5, 1.5),
        ),
        "smooth-floor-zero" => plan_err(PlanOptions {
            smooth: SmoothOptions {
                min_turning_radius_m: 0.0,
                ..Default::default()
            },
            ..Default::default()
        }),
        "smooth-reduction-one" => plan_err(PlanOptions {
            smooth: SmoothOptions {
                radius_reduction: 1.0,
                ..Default::default()
            },
            ..Default::default()
        }),
        "smooth-radius-below-floor" => plan_err(PlanOptions {
            smooth: SmoothOptions {
                turning_radius_m: 0.05,
                min_turning_radius_m: 0.1,
                ..Default::default()
            },
            ..Default::default()
        }),
        "smooth-coincident" | "smooth-one-waypoint" | "smooth-unreachable-heading" => {
            let mut cells = vec![true; 100];
            for ix in 1..9 {
                cells[5 * 10 + ix] = false;
            }
            let grid = OccupancyGrid::new(10, 10, 1.0, Point2::origin(), &cells).unwrap();
            let map = ObstacleMap::new(&grid);
            let (a, b) = (Point2::new(1.5, 5.5), Point2::new(8.5, 5.5));
            let wps: Vec<Point2<f64>> = match id {
                "smooth-coincident" => vec![a, a, b],
                "smooth-one-waypoint" => vec![a],
                _ => vec![a, b],
            };
            let o = SmoothOptions {
                turning_radius_m: 2.0,
                min_turning_radius_m: 0.5,
                clearance_m: 0.2,
                ..Default::default()
            };
            smooth_waypoints(&map, &wps, 0.0, std::f64::consts::PI, &o, &mut Vec::new())
                .unwrap_err()
        }
        "speed-vmax-zero" => plan_err(PlanOptions {
            speed: SpeedLaw::Fastest(SpeedLimits {
                v_max_mps: 0.0,
                ..Default::default()
            }),
            ..Default::default()
        }),
        "speed-constant-inf" => plan_err(PlanOptions {
            speed: SpeedLaw::Constant {
                v_mps: f64::INFINITY,
            },
            ..Default::default()
        }),
        "speed-dt-zero" => {
            let s = paper_scenario(PaperScenario::B);
            let mut o = s.options;
            o.dt_s = 0.0;
            plan_formation(
                &ObstacleMap::new(&s.grid),
                &s.formation,
                s.start,
                s.goal,
                &o,
            )
            .unwrap_err()
        }
        "formation-empty" => Formation::new(vec![], "x").unwrap_err(),
        "formation-overlap" => Formation::preset(Shape::Column, 2, 0.2, 0.15, lim).unwrap_err(),
        "formation-spacing-nan" => {
            Formation::preset(Shape::Wedge, 3, f64::NAN, 0.15, lim).unwrap_err()
        }
        "formation-radius-negative" => {
            Formation::preset(Shape::Wedge, 3, 0.6, -0.15, lim).unwrap_err()
        }
        "formation-limit-zero" => Formation::new(
            vec![RobotSpec {
                name: "R1".into(),
                p_m: 0.0,
                q_m: 0.0,
                radius_m: 0.1,
                limits: SpeedLimits {
                    omega_max_radps: 0.0,
                    ..lim
                },
                priority: 0,
            }],
            "x",
        )
        .unwrap_err(),
        "formation-blocked" => {
            let s = paper_scenario(PaperScenario::A);
            let mut robots = s.formation.robots().to_vec();
            robots[1].radius_m = 0.3;
            let f = Formation::new(robots, "wedge").unwrap();
            plan_formation(&ObstacleMap::new(&s.grid), &f, s.start, s.goal, &s.options).unwrap_err()
        }
        "movingai-terrain" => formation_core::io::load_map(temp_file(
            "t.map",
            b"type octile\nheight 1\nwidth 2\nmap\n.x\n",
        ))
        .unwrap_err(),
        "movingai-short-row" => formation_core::io::load_map(temp_file(
            "r.map",
            b"type octile\nheight 1\nwidth 3\nmap\n..\n",
        ))
        .unwrap_err(),
        "scen-fields" => formation_core::io::movingai::load_scenario(temp_file(
            "f.scen",
            b"version 1\n0\tm.map\t4\t3\t1\t0\t2\n",
        ))
        .unwrap_err(),
        "ros-missing-image" => formation_core::io::load_map(temp_file(
            "m.yaml",
            format!("image: nothing.pgm\norigin: [0, 0, 0]\n{YAML}").as_bytes(),
        ))
        .unwrap_err(),
        "ros-yaw" => formation_core::io::load_map(temp_file(
            "y.yaml",
            format!("image: x.pgm\norigin: [0, 0, 0.5]\n{YAML}").as_bytes(),
        ))
        .unwrap_err(),
        "ros-bad-image" => {
            temp_file("bad.pgm", b"this is not an image");
            formation_core::io::load_map(temp_file(
                "b.yaml",
                format!("image: bad.pgm\norigin: [0, 0, 0]\n{YAML}").as_bytes(),
            ))
            .unwrap_err()
        }
        "unknown-format" => formation_core::io::load_map(temp_file("map.txt", b"")).unwrap_err(),
        "batch-zero-threads" => {
            let (map, _) = open_map();
            let q = [(Point2::new(0.5, 0.5), Point2::new(2.5, 1.5))];
            formation_core::batch::search_batch(&map, &q, &d(), false, 0).unwrap_err()
        }
        _ => return None,
    })
}

/// The variant's name, from its `Debug` form.
fn kind(e: &PlanError) -> String {
    format!("{e:?}")
        .split(|c: char| !c.is_alphanumeric())
        .next()
        .unwrap()
        .to_string()
}

#[test]
fn every_catalogue_row_gets_its_error() {
    let table = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/bad-inputs.md"
    ))
    .unwrap();
    let mut checked = 0;
    for line in table
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| id"))
    {
        let cols: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        let (id, rust_kind, fragment) = (cols[0], cols[2], cols[4]);
        let got = case(id);
        if rust_kind == "-" {
            assert!(
                got.is_none(),
                "{id}: the table says Rust cannot express it, but a case exists"
            );
            continue;
        }
        let e = got.unwrap_or_else(|| panic!("{id}: no Rust case for this row"));
        assert_eq!(kind(&e), rust_kind, "{id}: {e}");
        assert!(
            e.to_string().contains(fragment),
            "{id}: {e:?} lacks {fragment:?}"
        );
        checked += 1;
    }
    assert!(checked >= 30, "{checked} rows checked");
}

//! Map loaders on the shared Moving AI and ROS maps, and their errors.
mod common;
use common::shared_data;
use formation_core::io::{self, movingai, ros};
use formation_core::PlanError;
use nalgebra::Point2;

#[test]
fn moving_ai_maps_load_with_lf_and_crlf() {
    // Berlin maps have CRLF line endings, the others LF.
    for (rel, w, h) in [
        ("street/Berlin_0_256.map", 256, 256),
        ("dao/den312d.map", 65, 81),
    ] {
        let path = shared_data().join("movingai/maps").join(rel);
        let grid = io::load_map(&path).unwrap();
        assert_eq!((grid.width(), grid.height()), (w, h), "{rel}");
        // Row r of the text is grid row h - 1 - r.
        let text = std::fs::read_to_string(&path).unwrap();
        let rows: Vec<&str> = text
            .lines()
            .skip(4)
            .map(|l| l.trim_end_matches('\r'))
            .collect();
        for (r, row) in rows.iter().enumerate() {
            for (x, ch) in row.bytes().enumerate() {
                assert_eq!(
                    grid.is_occupied(x as i64, (h - 1 - r) as i64),
                    ch != b'.',
                    "{rel} ({x}, {r})"
                );
            }
        }
    }
}

#[test]
fn scenario_points_are_free_cell_centres() {
    let scen = shared_data().join("movingai/scen/street/Berlin_0_256.map.scen");
    let problems = movingai::load_scenario(&scen).unwrap();
    assert_eq!(problems.len(), 930);
    let grid =
        movingai::load_map(movingai::find_scenario_map(&scen, &problems[0].map).unwrap()).unwrap();
    for p in &problems {
        for q in [p.start_point(), p.goal_point()] {
            let (ix, iy) = grid.cell_at(q).unwrap();
            assert!(!grid.is_occupied(ix as i64, iy as i64));
            assert_eq!(grid.cell_center(ix, iy), q);
        }
    }
}

#[test]
fn ros_turtlebot3_counts_match_map_server_rule() {
    let grid = io::load_map(shared_data().join("rosmaps/turtlebot3_world/map.yaml")).unwrap();
    assert_eq!((grid.width(), grid.height()), (384, 384));
    assert_eq!(grid.resolution_m(), 0.05);
    assert_eq!(grid.origin(), Point2::new(-10.0, -10.0));
    // SOURCE.md: 7,939 free pixels; occupied and unknown are both occupied for planning.
    assert_eq!(384 * 384 - grid.occupied_count(), 7_939);
}

#[test]
fn ros_willow_garage_loads() {
    let grid = io::load_map(shared_data().join("rosmaps/willow_garage/willow-full.yaml")).unwrap();
    assert_eq!((grid.width(), grid.height()), (584, 526));
    assert_eq!(584 * 526 - grid.occupied_count(), 134_715);
}

/// The same image as P5 (binary), P2 (ASCII) and PNG gives the same grid; image rows are top-down.
#[test]
fn pgm_p2_p5_and_png_agree() {
    let meta = ros::parse_yaml(
        "image: x\nresolution: 0.1\norigin: [1.0, 2.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
        "m.yaml",
    )
    .unwrap();
    // 3 x 2 pixels, top row: white, black, unknown grey; bottom row: white, white, black.
    let px = [254u8, 0, 205, 254, 254, 0];
    let mut p5 = b"P5\n3 2\n255\n".to_vec();
    p5.extend_from_slice(&px);
    let p2 = format!(
        "P2\n# comment\n3 2\n255\n{}\n",
        px.map(|v| v.to_string()).join(" ")
    );
    let mut png = Vec::new();
    image::GrayImage::from_raw(3, 2, px.to_vec())
        .unwrap()
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    let grids: Vec<_> = [p5, p2.into_bytes(), png]
        .iter()
        .map(|b| ros::grid_from_image(&meta, b, "img").unwrap())
        .collect();
    assert_eq!(grids[0], grids[1]);
    assert_eq!(grids[0], grids[2]);
    let g = &grids[0];
    let occ: Vec<bool> = (0..2)
        .flat_map(|iy| (0..3).map(move |ix| (ix, iy)))
        .map(|(ix, iy)| g.is_occupied(ix, iy))
        .collect();
    // Bottom grid row (iy = 0) is the image's last row.
    assert_eq!(occ, vec![false, false, true, false, true, true]);
    assert_eq!(g.origin(), Point2::new(1.0, 2.0));
}

#[test]
fn loader_errors_name_file_and_place() {
    let dir = std::env::temp_dir().join(format!("formation-loaders-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let yaml = dir.join("bad.yaml");
    std::fs::write(&yaml, "image: missing.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n").unwrap();
    let e = io::load_map(&yaml).unwrap_err();
    assert!(
        matches!(&e, PlanError::MapFile { location, .. } if location == "field image"),
        "{e}"
    );
    assert!(e.to_string().contains("missing.pgm"), "{e}");

    let cases = [
        ("origin: [0, 0]\n", "field origin"),
        ("origin: [0, 0, 0.5]\n", "field origin"),
        ("negate: 2\n", "field negate"),
        ("mode: fancy\n", "field mode"),
        ("free_thresh: 0.9\n", "field free_thresh"),
        ("occupied_thresh: 1.5\n", "field occupied_thresh"),
    ];
    let base = "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
    for (override_line, location) in cases {
        let key = override_line.split(':').next().unwrap();
        let text: String = base
            .lines()
            .filter(|l| !l.starts_with(key))
            .map(|l| format!("{l}\n"))
            .collect::<String>()
            + override_line;
        let e = ros::parse_yaml(&text, "m.yaml").unwrap_err();
        assert!(
            matches!(&e, PlanError::MapFile { location: l, .. } if l == location),
            "{override_line}: {e}"
        );
    }
    let e = ros::parse_yaml("resolution: 0.05\n", "m.yaml").unwrap_err();
    assert_eq!(e.to_string(), "m.yaml: field image: missing");
    let e = ros::parse_yaml("image: [unclosed\n", "m.yaml").unwrap_err();
    assert!(e.to_string().starts_with("m.yaml: line "), "{e}");
    let e = ros::grid_from_image(
        &ros::parse_yaml(base, "m.yaml").unwrap(),
        b"not an image",
        "m.pgm",
    )
    .unwrap_err();
    assert!(e.to_string().starts_with("m.pgm: file: cannot"), "{e}");

    let e = io::load_map(dir.join("nothing.map")).unwrap_err();
    assert!(e.to_string().contains("cannot read"), "{e}");
    let map = dir.join("bad.map");
    std::fs::write(&map, "type octile\nheight 1\nwidth 3\nmap\n..\n").unwrap();
    let e = io::load_map(&map).unwrap_err();
    assert!(
        e.to_string()
            .ends_with("line 5: row has 2 cells, the header gives width 3"),
        "{e}"
    );
    std::fs::write(&map, "type octile\nheight x\nwidth 3\nmap\n...\n").unwrap();
    assert!(io::load_map(&map)
        .unwrap_err()
        .to_string()
        .contains("line 2: height `x` is not a whole number"));
    std::fs::write(&map, [0xffu8, 0xfe, 0x00]).unwrap();
    assert!(io::load_map(&map)
        .unwrap_err()
        .to_string()
        .contains("not UTF-8"));
    let scen = dir.join("bad.scen");
    std::fs::write(&scen, "version 1\n0\tm.map\t4\t3\t1\t0\t2\n").unwrap();
    let e = movingai::load_scenario(&scen).unwrap_err();
    assert!(
        e.to_string().contains("line 2: 7 fields, expected 9"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

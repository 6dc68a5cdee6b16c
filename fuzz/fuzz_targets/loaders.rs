//! The Moving AI and ROS loaders on arbitrary bytes: a typed error or a consistent grid, no panic.
#![no_main]
use formation_core::io::{movingai, ros};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(g) = movingai::parse_map(&text, "fuzz.map") {
        assert_eq!(g.cells().len(), g.width() * g.height());
    }
    if let Ok(problems) = movingai::parse_scenario(&text, "fuzz.scen") {
        for p in problems {
            assert!(p.start.0 < p.width && p.goal.1 < p.height);
        }
    }
    let _ = ros::parse_yaml(&text, "fuzz.yaml");
    // The image decoders on the raw bytes, with valid meta data.
    let meta = ros::parse_yaml(
        "image: x\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
        "meta.yaml",
    )
    .expect("valid meta");
    if let Ok(g) = ros::grid_from_image(&meta, data, "fuzz.pgm") {
        assert_eq!(g.cells().len(), g.width() * g.height());
    }
});

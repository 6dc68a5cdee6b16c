//! ROS map_server maps: a YAML file naming a `.pgm` (P2 or P5) or `.png` image (DESIGN.md
//! section 2).
//!
//! Keys: `image`, `resolution`, `origin: [x, y, yaw]`, `negate`, `occupied_thresh`, `free_thresh`
//! and the optional `mode` (`trinary`, the default, `scale` or `raw`). As map_server does, a
//! pixel's occupancy is `p = (255 - v) / 255` (`v / 255` with `negate`), `v` the mean of its colour
//! channels; `p > occupied_thresh` is occupied, `p < free_thresh` free. Everything else is unknown,
//! and unknown is occupied for planning. In `raw` mode the pixel value is the occupancy in percent
//! (over 100 is unknown). Image rows are top-down; row 0 of the image is the top row of the grid.
//! A non-zero origin yaw is refused: the grid model is axis-aligned.

use crate::error::PlanError;
use crate::grid::OccupancyGrid;
use crate::io::movingai::read_text;
use nalgebra::Point2;
use std::path::Path;
use yaml_rust2::{Yaml, YamlLoader};

/// How map_server turns pixel values into occupancy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Trinary,
    Scale,
    Raw,
}

/// The parsed YAML of a ROS map.
#[derive(Debug, Clone, PartialEq)]
pub struct RosMapMeta {
    /// The image path as the YAML gives it.
    pub image: String,
    /// Cell side, metres.
    pub resolution_m: f64,
    /// World position of the lower-left pixel's corner, metres.
    pub origin: Point2<f64>,
    /// Whether white means occupied.
    pub negate: bool,
    /// Occupancy above which a pixel is occupied.
    pub occupied_thresh: f64,
    /// Occupancy below which a pixel is free.
    pub free_thresh: f64,
    mode: Mode,
}

/// Parses the YAML of a ROS map; `file` names it in errors.
///
/// ```
/// use formation_core::io::ros::parse_yaml;
/// let m = parse_yaml("image: m.pgm\nresolution: 0.05\norigin: [-10, -10.0, 0.0]\nnegate: 0\n\
///                     occupied_thresh: 0.65\nfree_thresh: 0.196\n", "m.yaml").unwrap();
/// assert_eq!(m.resolution_m, 0.05);
/// assert_eq!(m.origin, nalgebra::Point2::new(-10.0, -10.0));
/// let e = parse_yaml("image: m.pgm\nresolution: -1\norigin: [0, 0, 0]\nnegate: 0\n\
///                     occupied_thresh: 0.65\nfree_thresh: 0.196\n", "m.yaml").unwrap_err();
/// assert_eq!(e.to_string(), "m.yaml: field resolution: must be a finite number > 0, got -1");
/// ```
pub fn parse_yaml(text: &str, file: &str) -> Result<RosMapMeta, PlanError> {
    let docs = YamlLoader::load_from_str(text).map_err(|e| {
        PlanError::map_file(
            file,
            format!("line {}", e.marker().line()),
            format!("invalid YAML: {e}"),
        )
    })?;
    let doc = docs
        .first()
        .ok_or_else(|| PlanError::map_file(file, "file", "empty YAML document"))?;
    let field_err =
        |name: &str, problem: String| PlanError::map_file(file, format!("field {name}"), problem);
    let get = |name: &str| -> Result<&Yaml, PlanError> {
        match &doc[name] {
            Yaml::BadValue => Err(field_err(name, "missing".into())),
            v => Ok(v),
        }
    };
    let number = |v: &Yaml| v.as_f64().or_else(|| v.as_i64().map(|i| i as f64));
    let num_field = |name: &str| -> Result<f64, PlanError> {
        let v = get(name)?;
        number(v)
            .filter(|x| x.is_finite())
            .ok_or_else(|| field_err(name, format!("must be a finite number, got {}", show(v))))
    };
    let image = get("image")?
        .as_str()
        .filter(|s| !s.is_empty())
        .ok_or_else(|| field_err("image", "must be a file name".into()))?
        .to_string();
    let resolution_m = num_field("resolution")?;
    if resolution_m <= 0.0 {
        return Err(field_err(
            "resolution",
            format!("must be a finite number > 0, got {resolution_m}"),
        ));
    }
    let origin = get("origin")?;
    let o: Vec<f64> = origin
        .as_vec()
        .map(|a| {
            a.iter()
                .filter_map(number)
                .filter(|x| x.is_finite())
                .collect()
        })
        .unwrap_or_default();
    if o.len() != 3 || origin.as_vec().map(Vec::len) != Some(3) {
        return Err(field_err(
            "origin",
            format!(
                "must be [x, y, yaw] of 3 finite numbers, got {}",
                show(origin)
            ),
        ));
    }
    if o[2] != 0.0 {
        return Err(field_err(
            "origin",
            format!(
                "yaw {} rad is not supported: only axis-aligned maps (yaw 0)",
                o[2]
            ),
        ));
    }
    let negate = match get("negate")? {
        Yaml::Integer(0) | Yaml::Boolean(false) => false,
        Yaml::Integer(1) | Yaml::Boolean(true) => true,
        v => {
            return Err(field_err(
                "negate",
                format!("must be 0 or 1, got {}", show(v)),
            ))
        }
    };
    let occupied_thresh = num_field("occupied_thresh")?;
    let free_thresh = num_field("free_thresh")?;
    for (name, t) in [
        ("occupied_thresh", occupied_thresh),
        ("free_thresh", free_thresh),
    ] {
        if !(0.0..=1.0).contains(&t) {
            return Err(field_err(name, format!("must be in [0, 1], got {t}")));
        }
    }
    if free_thresh > occupied_thresh {
        return Err(field_err(
            "free_thresh",
            format!("{free_thresh} is above occupied_thresh {occupied_thresh}"),
        ));
    }
    let mode = match &doc["mode"] {
        Yaml::BadValue => Mode::Trinary,
        v => match v.as_str() {
            Some("trinary") => Mode::Trinary,
            Some("scale") => Mode::Scale,
            Some("raw") => Mode::Raw,
            _ => {
                return Err(field_err(
                    "mode",
                    format!("must be trinary, scale or raw, got {}", show(v)),
                ))
            }
        },
    };
    Ok(RosMapMeta {
        image,
        resolution_m,
        origin: Point2::new(o[0], o[1]),
        negate,
        occupied_thresh,
        free_thresh,
        mode,
    })
}

fn show(v: &Yaml) -> String {
    match v {
        Yaml::Real(s) | Yaml::String(s) => format!("`{s}`"),
        Yaml::Integer(i) => i.to_string(),
        Yaml::Boolean(b) => b.to_string(),
        Yaml::Array(_) => "a list".into(),
        Yaml::Hash(_) => "a mapping".into(),
        _ => "nothing".into(),
    }
}

/// Builds the grid from the meta data and an image's bytes (PGM P2/P5 or PNG); `file` names the
/// image in errors.
pub fn grid_from_image(
    meta: &RosMapMeta,
    image_bytes: &[u8],
    file: &str,
) -> Result<OccupancyGrid, PlanError> {
    let img = image::ImageReader::new(std::io::Cursor::new(image_bytes))
        .with_guessed_format()
        .map_err(|e| PlanError::map_file(file, "file", format!("cannot read image: {e}")))?
        .decode()
        .map_err(|e| {
            PlanError::map_file(
                file,
                "file",
                format!("cannot decode image (PGM P2/P5 or PNG): {e}"),
            )
        })?;
    let rgb = img.to_rgb8();
    let (w, h) = (rgb.width() as usize, rgb.height() as usize);
    let mut cells = vec![false; w * h];
    for (x, y, px) in rgb.enumerate_pixels() {
        let v = (px[0] as f64 + px[1] as f64 + px[2] as f64) / 3.0;
        let occupied = match meta.mode {
            Mode::Raw => {
                let p = v.round();
                p > 100.0 || p / 100.0 >= meta.free_thresh
            }
            Mode::Trinary | Mode::Scale => {
                let p = if meta.negate {
                    v / 255.0
                } else {
                    (255.0 - v) / 255.0
                };
                // Occupied above the threshold; unknown (between the thresholds) is occupied too.
                p >= meta.free_thresh
            }
        };
        let iy = h - 1 - y as usize;
        cells[iy * w + x as usize] = occupied;
    }
    OccupancyGrid::new(w, h, meta.resolution_m, meta.origin, &cells)
        .map_err(|e| PlanError::map_file(file, "file", e.to_string()))
}

/// Loads a ROS map_server map from its YAML file (the image is found relative to it).
pub fn load_map(yaml_path: impl AsRef<Path>) -> Result<OccupancyGrid, PlanError> {
    let yaml_path = yaml_path.as_ref();
    let meta = parse_yaml(&read_text(yaml_path)?, &yaml_path.display().to_string())?;
    let image_path = yaml_path
        .parent()
        .unwrap_or(Path::new("."))
        .join(&meta.image);
    let bytes = std::fs::read(&image_path).map_err(|e| {
        PlanError::map_file(
            yaml_path.display().to_string(),
            "field image",
            format!("cannot read `{}`: {e}", image_path.display()),
        )
    })?;
    grid_from_image(&meta, &bytes, &image_path.display().to_string())
}

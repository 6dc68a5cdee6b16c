//! Moving AI benchmark maps (`.map`) and scenarios (`.scen`), CRLF or LF (DESIGN.md section 2).
//!
//! Maps load with resolution 1 m and origin (0, 0). Text row `r` becomes grid row
//! `iy = height - 1 - r`; a scenario point `(x, y)` is the centre of cell `(x, height - 1 - y)`.
//! `.`, `G` and `S` (swamp) are free; `@`, `O`, `T` and `W` (water) are occupied.

use crate::error::PlanError;
use crate::grid::OccupancyGrid;
use nalgebra::Point2;
use std::path::{Path, PathBuf};

/// Parses the text of a Moving AI `.map` file; `file` names it in errors.
///
/// ```
/// use formation_core::io::movingai::parse_map;
/// let grid = parse_map("type octile\nheight 2\nwidth 3\nmap\n..@\nT..\n", "tiny.map").unwrap();
/// assert_eq!((grid.width(), grid.height()), (3, 2));
/// assert!(grid.is_occupied(2, 1)); // the '@' of the top text row
/// assert!(grid.is_occupied(0, 0)); // the 'T' of the bottom text row
/// assert!(!grid.is_occupied(1, 0));
/// ```
pub fn parse_map(text: &str, file: &str) -> Result<OccupancyGrid, PlanError> {
    let err =
        |line: usize, problem: String| PlanError::map_file(file, format!("line {line}"), problem);
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')));
    let (mut width, mut height) = (None, None);
    let mut saw_map = false;
    for (no, line) in lines.by_ref() {
        let mut words = line.split_whitespace();
        match (words.next(), words.next()) {
            (Some("map"), None) => {
                saw_map = true;
                break;
            }
            (Some("type"), _) => {}
            (Some(key @ ("width" | "height")), Some(value)) => {
                let v: usize = value
                    .parse()
                    .map_err(|_| err(no, format!("{key} `{value}` is not a whole number")))?;
                if key == "width" {
                    width = Some(v);
                } else {
                    height = Some(v);
                }
            }
            (None, _) => {}
            _ => return Err(err(no, format!("unexpected header line `{line}`"))),
        }
    }
    if !saw_map {
        return Err(PlanError::map_file(file, "header", "no `map` line"));
    }
    let width = width.ok_or_else(|| PlanError::map_file(file, "header", "no `width` line"))?;
    let height = height.ok_or_else(|| PlanError::map_file(file, "header", "no `height` line"))?;
    if width == 0 || height == 0 {
        return Err(PlanError::map_file(
            file,
            "header",
            format!("empty map {width} x {height}"),
        ));
    }
    if width
        .checked_mul(height)
        .is_none_or(|n| n > crate::grid::MAX_CELLS)
    {
        return Err(PlanError::map_file(
            file,
            "header",
            format!(
                "map {width} x {height} exceeds {} cells",
                crate::grid::MAX_CELLS
            ),
        ));
    }
    let mut cells = vec![false; width * height];
    let mut rows = 0;
    for (no, line) in lines {
        if rows == height {
            if line.trim().is_empty() {
                continue;
            }
            return Err(err(
                no,
                format!("more than the {height} rows the header gives"),
            ));
        }
        let bytes = line.as_bytes();
        if bytes.len() != width {
            return Err(err(
                no,
                format!(
                    "row has {} cells, the header gives width {width}",
                    bytes.len()
                ),
            ));
        }
        let iy = height - 1 - rows;
        for (ix, &b) in bytes.iter().enumerate() {
            cells[iy * width + ix] = match b {
                b'.' | b'G' | b'S' => false,
                b'@' | b'O' | b'T' | b'W' => true,
                _ => {
                    return Err(err(
                        no,
                        format!(
                            "column {}: unknown terrain `{}`",
                            ix + 1,
                            char::from(b).escape_default()
                        ),
                    ))
                }
            };
        }
        rows += 1;
    }
    if rows != height {
        return Err(PlanError::map_file(
            file,
            "end of file",
            format!("only {rows} of the {height} rows the header gives"),
        ));
    }
    OccupancyGrid::new(width, height, 1.0, Point2::origin(), &cells)
}

/// Loads a Moving AI `.map` file.
pub fn load_map(path: impl AsRef<Path>) -> Result<OccupancyGrid, PlanError> {
    let path = path.as_ref();
    parse_map(&read_text(path)?, &path.display().to_string())
}

/// One problem of a Moving AI scenario file.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioProblem {
    /// Difficulty bucket (0 first).
    pub bucket: u32,
    /// The map as the file names it.
    pub map: String,
    /// Map width in cells.
    pub width: usize,
    /// Map height in cells.
    pub height: usize,
    /// Start column and text row (counted from the top).
    pub start: (usize, usize),
    /// Goal column and text row (counted from the top).
    pub goal: (usize, usize),
    /// Optimal 8-connected length (diagonals sqrt 2, no corner cutting), cells.
    pub optimal_length: f64,
}

impl ScenarioProblem {
    /// The start as a world point of a map loaded by [`parse_map`] (centre of its cell, metres).
    ///
    /// ```
    /// use formation_core::io::movingai::parse_scenario;
    /// let p = parse_scenario("version 1\n0\tm.map\t4\t3\t1\t0\t2\t2\t2.4\n", "x.scen").unwrap();
    /// assert_eq!(p[0].start_point(), nalgebra::Point2::new(1.5, 2.5));
    /// assert_eq!(p[0].goal_point(), nalgebra::Point2::new(2.5, 0.5));
    /// ```
    pub fn start_point(&self) -> Point2<f64> {
        self.world(self.start)
    }

    /// The goal as a world point (see [`ScenarioProblem::start_point`]).
    pub fn goal_point(&self) -> Point2<f64> {
        self.world(self.goal)
    }

    fn world(&self, (x, y): (usize, usize)) -> Point2<f64> {
        Point2::new(x as f64 + 0.5, self.height as f64 - 1.0 - y as f64 + 0.5)
    }
}

/// Parses the text of a Moving AI `.scen` file; `file` names it in errors.
pub fn parse_scenario(text: &str, file: &str) -> Result<Vec<ScenarioProblem>, PlanError> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let no = i + 1;
        let line = line.trim_end_matches('\r');
        if line.trim().is_empty() || (i == 0 && line.starts_with("version")) {
            continue;
        }
        let err = |problem: String| PlanError::map_file(file, format!("line {no}"), problem);
        let f: Vec<&str> = line.split('\t').collect();
        let f: Vec<&str> = if f.len() == 9 {
            f
        } else {
            line.split_whitespace().collect()
        };
        if f.len() != 9 {
            return Err(err(format!(
                "{} fields, expected 9 (bucket map width height sx sy gx gy optimal)",
                f.len()
            )));
        }
        let int = |k: usize, name: &str| -> Result<usize, PlanError> {
            f[k].trim()
                .parse()
                .map_err(|_| err(format!("{name} `{}` is not a whole number", f[k])))
        };
        let optimal_length: f64 = f[8]
            .trim()
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite() && *v >= 0.0)
            .ok_or_else(|| {
                err(format!(
                    "optimal length `{}` is not a finite number >= 0",
                    f[8]
                ))
            })?;
        let p = ScenarioProblem {
            bucket: int(0, "bucket")? as u32,
            map: f[1].trim().to_string(),
            width: int(2, "width")?,
            height: int(3, "height")?,
            start: (int(4, "start x")?, int(5, "start y")?),
            goal: (int(6, "goal x")?, int(7, "goal y")?),
            optimal_length,
        };
        for (name, (x, y)) in [("start", p.start), ("goal", p.goal)] {
            if x >= p.width || y >= p.height {
                return Err(err(format!(
                    "{name} ({x}, {y}) is outside the {} x {} map",
                    p.width, p.height
                )));
            }
        }
        out.push(p);
    }
    Ok(out)
}

/// Loads a Moving AI `.scen` file.
pub fn load_scenario(path: impl AsRef<Path>) -> Result<Vec<ScenarioProblem>, PlanError> {
    let path = path.as_ref();
    parse_scenario(&read_text(path)?, &path.display().to_string())
}

/// Where the map a scenario names is, as the benchmark is laid out: next to the scenario file, at
/// the path it gives relative to the scenario's folder or to two folders up, or in
/// `../../maps/<set>/` where `<set>` is the scenario's folder name. `None` if none exists.
pub fn find_scenario_map(scen_path: &Path, map_field: &str) -> Option<PathBuf> {
    let dir = scen_path.parent().unwrap_or(Path::new("."));
    let name = Path::new(map_field).file_name()?;
    let mut candidates = vec![dir.join(name), dir.join(map_field)];
    if let Some(root) = dir.parent().and_then(Path::parent) {
        if let Some(set) = dir.file_name() {
            candidates.push(root.join("maps").join(set).join(name));
        }
        candidates.push(root.join(map_field));
    }
    candidates.into_iter().find(|p| p.is_file())
}

pub(crate) fn read_text(path: &Path) -> Result<String, PlanError> {
    let bytes = std::fs::read(path).map_err(|e| {
        PlanError::map_file(
            path.display().to_string(),
            "file",
            format!("cannot read: {e}"),
        )
    })?;
    String::from_utf8(bytes).map_err(|e| {
        PlanError::map_file(
            path.display().to_string(),
            "file",
            format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crlf_and_lf_parse_alike() {
        let lf = "type octile\nheight 2\nwidth 2\nmap\n.@\n..\n";
        let crlf = lf.replace('\n', "\r\n");
        assert_eq!(parse_map(lf, "a").unwrap(), parse_map(&crlf, "b").unwrap());
    }

    #[test]
    fn errors_name_file_and_line() {
        let e = parse_map("type octile\nheight 2\nwidth 2\nmap\n.@\n.x\n", "m.map").unwrap_err();
        assert_eq!(
            e.to_string(),
            "m.map: line 6: column 2: unknown terrain `x`"
        );
        let e = parse_map("type octile\nheight 3\nwidth 2\nmap\n.@\n..\n", "m.map").unwrap_err();
        assert!(e.to_string().contains("only 2 of the 3 rows"), "{e}");
        let e =
            parse_scenario("version 1\n0\tm.map\t4\t3\t1\t0\t2\t9\t2.4\n", "s.scen").unwrap_err();
        assert_eq!(
            e.to_string(),
            "s.scen: line 2: goal (2, 9) is outside the 4 x 3 map"
        );
    }
}

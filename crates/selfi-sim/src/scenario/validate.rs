//! Loading and validation of scenarios.

use std::path::Path;

use parry2d::math::{Isometry, Point, Vector};
use parry2d::query;
use parry2d::shape::{Ball, Cuboid, Segment};

use crate::parse_excerpt::{json_error_message, toml_error_message};

use super::error::{ScenarioError, ScenarioErrorKind};
use super::schema::{Appearance, Scenario, ShapeSpec, WallSpec, Xy};

/// Built-in scenarios shipped with the project, `(name, TOML text)`.
pub const BUILTIN_SCENARIOS: &[(&str, &str)] = &[
    ("env1", include_str!("../../scenarios/env1.toml")),
    ("env2", include_str!("../../scenarios/env2.toml")),
    ("env3", include_str!("../../scenarios/env3.toml")),
];

/// Clearance a route must keep from walls, glass and furniture (m): the robot body radius.
pub const ROUTE_CLEARANCE: f32 = 0.3;

/// Most entries of each list of a scenario (`walls`, `glass`, `furniture`,
/// `small_objects`, `floors`, `markers`, `pedestrians`): `10_000`, about 50
/// times the largest built-in list. Sizes beyond it are refused by
/// validation before anything is built or allocated from them.
pub const MAX_LIST_ENTRIES: usize = 10_000;

/// Most points of one polyline or polygon (a wall, a floor, the robot's route,
/// a pedestrian route): `10_000`.
pub const MAX_POINTS: usize = 10_000;

/// Most pedestrians of a scenario, a stream (`repeat.count`) counting each of
/// its members: `10_000` (the built-ins have 5–22; the crowd simulation is
/// quadratic in this number).
pub const MAX_PEDESTRIANS: u64 = 10_000;

/// Range of an appearance's pattern `period` (m): `[0.2, 100]`. The renderer
/// draws no pattern finer than 0.2 m.
pub const APPEARANCE_PERIOD_RANGE: (f32, f32) = (0.2, 100.0);

impl Scenario {
    /// Parse and validate a scenario from TOML text; `source` names it in errors.
    pub fn from_toml_str(text: &str, source: &str) -> Result<Self, ScenarioError> {
        let scenario: Scenario = toml::from_str(text).map_err(|e| ScenarioError {
            source_name: source.to_string(),
            kind: ScenarioErrorKind::Parse(toml_error_message(text, &e)),
        })?;
        scenario.validate(source)?;
        Ok(scenario)
    }

    /// Parse and validate a scenario from JSON text; `source` names it in errors.
    pub fn from_json_str(text: &str, source: &str) -> Result<Self, ScenarioError> {
        let scenario: Scenario = serde_json::from_str(text).map_err(|e| ScenarioError {
            source_name: source.to_string(),
            kind: ScenarioErrorKind::Parse(json_error_message(text, &e)),
        })?;
        scenario.validate(source)?;
        Ok(scenario)
    }

    /// Load a scenario file (`.toml` or `.json`).
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let source = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
            source_name: source.clone(),
            kind: ScenarioErrorKind::Io(e),
        })?;
        if path.extension().is_some_and(|e| e == "json") {
            Self::from_json_str(&text, &source)
        } else {
            Self::from_toml_str(&text, &source)
        }
    }

    /// A built-in scenario by name (`env1`, `env2`, `env3`).
    pub fn builtin(name: &str) -> Option<Self> {
        BUILTIN_SCENARIOS
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(n, text)| {
                Self::from_toml_str(text, n)
                    .unwrap_or_else(|e| panic!("built-in scenario {n} is invalid: {e}"))
            })
    }

    /// TOML text of a built-in scenario.
    pub fn builtin_source(name: &str) -> Option<&'static str> {
        BUILTIN_SCENARIOS
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, t)| *t)
    }

    /// A built-in name or a path to a scenario file.
    pub fn resolve(name_or_path: &str) -> Result<Self, ScenarioError> {
        if let Some(s) = Self::builtin(name_or_path) {
            return Ok(s);
        }
        let path = Path::new(name_or_path);
        if path.exists() {
            return Self::load(path);
        }
        Err(ScenarioError {
            source_name: name_or_path.to_string(),
            kind: ScenarioErrorKind::Unknown {
                builtins: BUILTIN_SCENARIOS
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", "),
            },
        })
    }

    /// Serialise back to TOML (used to embed the scenario in run logs).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("a scenario always serialises to TOML")
    }

    /// Total length of the robot route (m).
    pub fn route_length(&self) -> f32 {
        self.route
            .waypoints
            .windows(2)
            .map(|w| dist(w[0], w[1]))
            .sum()
    }

    /// Check every field; the error names the first offending one.
    pub fn validate(&self, source: &str) -> Result<(), ScenarioError> {
        let bad = |field: String, msg: String| Err(ScenarioError::invalid(source, field, msg));
        if self.name.trim().is_empty() {
            return bad("name".into(), "must not be empty".into());
        }
        self.check_sizes(source)?;
        for (kind, list, default_thickness) in
            [("walls", &self.walls, 0.15), ("glass", &self.glass, 0.05)]
        {
            for (i, w) in list.iter().enumerate() {
                let f = format!("{kind}[{i}]");
                if w.points.len() < 2 {
                    return bad(format!("{f}.points"), "needs at least 2 points".into());
                }
                check_points(source, &format!("{f}.points"), &w.points)?;
                let t = w.thickness.unwrap_or(default_thickness);
                if !(t > 0.0 && t <= 1.0) {
                    return bad(
                        format!("{f}.thickness"),
                        format!("must be in (0, 1] m (got {t})"),
                    );
                }
                let h = w.height.unwrap_or(2.5);
                if !(h > 0.0 && h <= 10.0) {
                    return bad(
                        format!("{f}.height"),
                        format!("must be in (0, 10] m (got {h})"),
                    );
                }
                for (j, s) in w.points.windows(2).enumerate() {
                    if dist(s[0], s[1]) < 1e-3 {
                        return bad(
                            format!("{f}.points[{}]", j + 1),
                            "repeats the previous point".into(),
                        );
                    }
                }
                check_appearance(source, &f, w.appearance.as_ref())?;
            }
        }
        for (i, fu) in self.furniture.iter().enumerate() {
            let f = format!("furniture[{i}]");
            check_shape(source, &f, &fu.shape)?;
            let h = fu.height.unwrap_or(0.75);
            if !(0.4..=1.0).contains(&h) {
                return bad(
                    format!("{f}.height"),
                    format!("furniture is 0.4–1.0 m high (got {h})"),
                );
            }
            check_appearance(source, &f, fu.appearance.as_ref())?;
        }
        for (i, o) in self.small_objects.iter().enumerate() {
            let f = format!("small_objects[{i}]");
            check_shape(source, &f, &o.shape)?;
            let h = o.height.unwrap_or(if o.thin_legged { 0.8 } else { 0.25 });
            let max_h = if o.thin_legged { 1.1 } else { 0.35 };
            if !(h >= 0.05 && h <= max_h) {
                return bad(
                    format!("{f}.height"),
                    format!("must be in [0.05, {max_h}] m for this kind (got {h})"),
                );
            }
            if !(o.jitter >= 0.0 && o.jitter <= 2.0) {
                return bad(
                    format!("{f}.jitter"),
                    format!("must be in [0, 2] m (got {})", o.jitter),
                );
            }
        }
        for (i, fl) in self.floors.iter().enumerate() {
            let f = format!("floors[{i}]");
            if fl.polygon.len() < 3 {
                return bad(format!("{f}.polygon"), "needs at least 3 vertices".into());
            }
            check_points(source, &format!("{f}.polygon"), &fl.polygon)?;
            if let Some(t) = fl.tile
                && !(t >= 0.0 && t.is_finite())
            {
                return bad(format!("{f}.tile"), format!("must be >= 0 m (got {t})"));
            }
        }
        let mut ids = std::collections::BTreeSet::new();
        for (i, m) in self.markers.iter().enumerate() {
            let f = format!("markers[{i}]");
            check_points(source, &format!("{f}.position"), &[m.position])?;
            if !m.heading.is_finite() {
                return bad(format!("{f}.heading"), "must be finite".into());
            }
            if !ids.insert(m.id) {
                return bad(format!("{f}.id"), format!("duplicate marker id {}", m.id));
            }
        }
        let wp = &self.route.waypoints;
        if wp.len() < 4 {
            return bad(
                "route.waypoints".into(),
                format!("needs at least 4 points (got {})", wp.len()),
            );
        }
        check_points(source, "route.waypoints", wp)?;
        if dist(wp[0], wp[wp.len() - 1]) > 1e-3 {
            return bad(
                "route.waypoints".into(),
                "the route must be a closed loop: the last waypoint must equal the first".into(),
            );
        }
        for (j, s) in wp.windows(2).enumerate() {
            if dist(s[0], s[1]) < 1e-3 {
                return bad(
                    format!("route.waypoints[{}]", j + 1),
                    "repeats the previous waypoint".into(),
                );
            }
        }
        self.check_path_clear(source, "route.waypoints", wp, ROUTE_CLEARANCE)?;
        for (i, p) in self.pedestrians.iter().enumerate() {
            let f = format!("pedestrians[{i}]");
            if p.route.len() < 2 {
                return bad(format!("{f}.route"), "needs at least 2 points".into());
            }
            check_points(source, &format!("{f}.route"), &p.route)?;
            for (j, s) in p.route.windows(2).enumerate() {
                if dist(s[0], s[1]) < 1e-3 {
                    return bad(
                        format!("{f}.route[{}]", j + 1),
                        format!(
                            "pedestrian {i}'s route repeats its previous point ({}, {})",
                            s[1][0], s[1][1]
                        ),
                    );
                }
            }
            self.check_path_clear(source, &format!("{f}.route"), &p.route, 0.2)?;
            if !(p.spawn_time >= 0.0 && p.spawn_time.is_finite()) {
                return bad(
                    format!("{f}.spawn_time"),
                    format!("must be >= 0 s (got {})", p.spawn_time),
                );
            }
            if let Some(v) = p.speed
                && !(0.8..=1.4).contains(&v)
            {
                return bad(
                    format!("{f}.speed"),
                    format!("must be in [0.8, 1.4] m/s (got {v})"),
                );
            }
            if !(p.dwell >= 0.0 && p.dwell.is_finite()) {
                return bad(
                    format!("{f}.dwell"),
                    format!("must be >= 0 s (got {})", p.dwell),
                );
            }
            if let Some(r) = p.repeat {
                if r.count == 0 {
                    return bad(format!("{f}.repeat.count"), "must be at least 1".into());
                }
                if !(r.interval > 0.0 && r.interval.is_finite()) {
                    return bad(
                        format!("{f}.repeat.interval"),
                        format!("must be > 0 s (got {})", r.interval),
                    );
                }
            }
        }
        Ok(())
    }

    /// Refuse lists, polylines and pedestrian counts beyond their bounds
    /// ([`MAX_LIST_ENTRIES`], [`MAX_POINTS`], [`MAX_PEDESTRIANS`]).
    fn check_sizes(&self, source: &str) -> Result<(), ScenarioError> {
        let too_many = |field: &str, n: usize, max: usize, what: &str| {
            Err(ScenarioError::invalid(
                source,
                field,
                format!("has {n} {what}, at most {max} are allowed"),
            ))
        };
        let lists = [
            ("walls", self.walls.len()),
            ("glass", self.glass.len()),
            ("furniture", self.furniture.len()),
            ("small_objects", self.small_objects.len()),
            ("floors", self.floors.len()),
            ("markers", self.markers.len()),
            ("pedestrians", self.pedestrians.len()),
        ];
        for (field, n) in lists {
            if n > MAX_LIST_ENTRIES {
                return too_many(field, n, MAX_LIST_ENTRIES, "entries");
            }
        }
        let mut polylines: Vec<(String, usize)> = Vec::new();
        for (kind, list) in [("walls", &self.walls), ("glass", &self.glass)] {
            for (i, w) in list.iter().enumerate() {
                polylines.push((format!("{kind}[{i}].points"), w.points.len()));
            }
        }
        for (i, fl) in self.floors.iter().enumerate() {
            polylines.push((format!("floors[{i}].polygon"), fl.polygon.len()));
        }
        polylines.push(("route.waypoints".into(), self.route.waypoints.len()));
        for (i, p) in self.pedestrians.iter().enumerate() {
            polylines.push((format!("pedestrians[{i}].route"), p.route.len()));
        }
        for (field, n) in polylines {
            if n > MAX_POINTS {
                return too_many(&field, n, MAX_POINTS, "points");
            }
        }
        let mut total = 0u64;
        for (i, p) in self.pedestrians.iter().enumerate() {
            let count = p.repeat.map_or(1, |r| u64::from(r.count));
            if count > MAX_PEDESTRIANS {
                return Err(ScenarioError::invalid(
                    source,
                    format!("pedestrians[{i}].repeat.count"),
                    format!("is {count}, at most {MAX_PEDESTRIANS} pedestrians are allowed"),
                ));
            }
            total += count;
            if total > MAX_PEDESTRIANS {
                return Err(ScenarioError::invalid(
                    source,
                    format!("pedestrians[{i}]"),
                    format!(
                        "brings the pedestrians to {total} (a stream counts each member), at most {MAX_PEDESTRIANS} are allowed"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Refuse a polyline that passes through (or within `clearance` of) a
    /// wall, a glass wall or furniture.
    fn check_path_clear(
        &self,
        source: &str,
        field: &str,
        path: &[Xy],
        clearance: f32,
    ) -> Result<(), ScenarioError> {
        for (j, s) in path.windows(2).enumerate() {
            let seg = Segment::new(Point::new(s[0][0], s[0][1]), Point::new(s[1][0], s[1][1]));
            let id = Isometry::identity();
            let mut hit: Option<String> = None;
            for (kind, list) in [("walls", &self.walls), ("glass", &self.glass)] {
                for (i, w) in list.iter().enumerate() {
                    for (k, (a, b)) in wall_segments(w).enumerate() {
                        let thick =
                            w.thickness
                                .unwrap_or(if kind == "glass" { 0.05 } else { 0.15 });
                        let (iso, cub) = segment_cuboid(a, b, thick);
                        let d = query::distance(&id, &seg, &iso, &cub).unwrap_or(f32::INFINITY);
                        if d < clearance {
                            hit = Some(format!("{kind}[{i}] (segment {k})"));
                        }
                    }
                }
            }
            for (i, fu) in self.furniture.iter().enumerate() {
                let d = shape_distance(&seg, &fu.shape);
                if d < clearance {
                    hit = Some(format!("furniture[{i}]"));
                }
            }
            if let Some(what) = hit {
                return Err(ScenarioError::invalid(
                    source,
                    format!("{field}[{j}..{}]", j + 1),
                    format!(
                        "segment ({:.2}, {:.2}) -> ({:.2}, {:.2}) passes through or within {clearance} m of {what}",
                        s[0][0], s[0][1], s[1][0], s[1][1]
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// The consecutive segments of a wall polyline.
pub fn wall_segments(w: &WallSpec) -> impl Iterator<Item = (Xy, Xy)> + '_ {
    let n = w.points.len();
    let extra = if w.closed && n > 2 { 1 } else { 0 };
    (0..n - 1 + extra).map(move |i| (w.points[i], w.points[(i + 1) % n]))
}

/// The oriented cuboid of a wall segment of given thickness.
pub fn segment_cuboid(a: Xy, b: Xy, thickness: f32) -> (Isometry<f32>, Cuboid) {
    let dx = b[0] - a[0];
    let dy = b[1] - a[1];
    let len = (dx * dx + dy * dy).sqrt();
    let iso = Isometry::new(
        Vector::new((a[0] + b[0]) * 0.5, (a[1] + b[1]) * 0.5),
        dy.atan2(dx),
    );
    (
        iso,
        Cuboid::new(Vector::new(len * 0.5 + thickness * 0.5, thickness * 0.5)),
    )
}

fn shape_distance(seg: &Segment, shape: &ShapeSpec) -> f32 {
    let id = Isometry::identity();
    match *shape {
        ShapeSpec::Box {
            center,
            size,
            angle,
        } => {
            let iso = Isometry::new(Vector::new(center[0], center[1]), angle);
            let cub = Cuboid::new(Vector::new(size[0] * 0.5, size[1] * 0.5));
            query::distance(&id, seg, &iso, &cub).unwrap_or(f32::INFINITY)
        }
        ShapeSpec::Circle { center, radius } => {
            let iso = Isometry::translation(center[0], center[1]);
            query::distance(&id, seg, &iso, &Ball::new(radius)).unwrap_or(f32::INFINITY)
        }
    }
}

fn check_points(source: &str, field: &str, pts: &[Xy]) -> Result<(), ScenarioError> {
    for (i, p) in pts.iter().enumerate() {
        if !(p[0].is_finite() && p[1].is_finite()) || p[0].abs() > 1e4 || p[1].abs() > 1e4 {
            return Err(ScenarioError::invalid(
                source,
                format!("{field}[{i}]"),
                format!(
                    "coordinates must be finite and within 10 km (got [{}, {}])",
                    p[0], p[1]
                ),
            ));
        }
    }
    Ok(())
}

fn check_shape(source: &str, field: &str, s: &ShapeSpec) -> Result<(), ScenarioError> {
    check_points(source, &format!("{field}.shape.center"), &[s.center()])?;
    match *s {
        ShapeSpec::Box { size, angle, .. } => {
            if !(size[0] > 0.0 && size[1] > 0.0 && size[0] <= 50.0 && size[1] <= 50.0) {
                return Err(ScenarioError::invalid(
                    source,
                    format!("{field}.shape.size"),
                    format!(
                        "both extents must be in (0, 50] m (got [{}, {}])",
                        size[0], size[1]
                    ),
                ));
            }
            if !angle.is_finite() {
                return Err(ScenarioError::invalid(
                    source,
                    format!("{field}.shape.angle"),
                    "must be finite",
                ));
            }
        }
        ShapeSpec::Circle { radius, .. } => {
            if !(radius > 0.0 && radius <= 25.0) {
                return Err(ScenarioError::invalid(
                    source,
                    format!("{field}.shape.radius"),
                    format!("must be in (0, 25] m (got {radius})"),
                ));
            }
        }
    }
    Ok(())
}

/// Refuse an appearance whose `period` is not a finite length in
/// [`APPEARANCE_PERIOD_RANGE`]; `field` is the owner (`walls[2]`).
fn check_appearance(
    source: &str,
    field: &str,
    appearance: Option<&Appearance>,
) -> Result<(), ScenarioError> {
    let (lo, hi) = APPEARANCE_PERIOD_RANGE;
    match appearance {
        Some(a) if !(a.period >= lo && a.period <= hi) => Err(ScenarioError::invalid(
            source,
            format!("{field}.appearance.period"),
            format!("must be in [{lo}, {hi}] m (got {})", a.period),
        )),
        _ => Ok(()),
    }
}

fn dist(a: Xy, b: Xy) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

//! Scenario files: the built-in environments are drivable and complete, and
//! files with mistakes are refused with messages that name the field.

mod common;

use common::broken_scenario::{BASE, refuse};
use common::route_geometry::{
    CHAIR_CLEARANCE, PEDESTRIAN_CLEARANCE, ROUTE_CLEARANCE, extent, p, project_on_path, samples,
};
use nalgebra::{Point2, Vector2};
use selfi_sim::scenario::{ObstacleSet, Scenario, ScenarioErrorKind, ShapeSpec, SmallObjectSet};
use selfi_sim::world::{ObstacleKind, StaticWorld};

/// Route sampling step (m).
const STEP: f32 = 0.25;

// ------------------------------------------------------------ helpers ----

/// Unit direction of the route at arc length `s`.
fn direction_at(path: &[[f32; 2]], s: f32) -> Vector2<f32> {
    let mut s0 = 0.0;
    for w in path.windows(2) {
        let ab = p(w[1]) - p(w[0]);
        if s <= s0 + ab.norm() {
            return ab.normalize();
        }
        s0 += ab.norm();
    }
    let n = path.len();
    (p(path[n - 1]) - p(path[n - 2])).normalize()
}

/// The static world without any small object (they are meant to be on the route).
fn world_without_small_objects(s: &Scenario) -> StaticWorld {
    let mut bare = s.clone();
    bare.small_objects.clear();
    StaticWorld::build(&bare, ObstacleSet::None, 0)
}

/// The static world with only the always-present small objects (chairs).
fn world_with_chairs(s: &Scenario) -> StaticWorld {
    StaticWorld::build(s, ObstacleSet::None, 0)
}

fn pedestrian_count(s: &Scenario) -> u32 {
    s.pedestrians
        .iter()
        .map(|p| p.repeat.map_or(1, |r| r.count))
        .sum()
}

fn objects_of(s: &Scenario, set: SmallObjectSet) -> Vec<&selfi_sim::scenario::SmallObjectSpec> {
    s.small_objects.iter().filter(|o| o.set == set).collect()
}

fn segments_cross(a: [f32; 2], b: [f32; 2], c: [f32; 2], d: [f32; 2]) -> bool {
    let orient = |p: [f32; 2], q: [f32; 2], r: [f32; 2]| {
        (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    };
    let (o1, o2) = (orient(a, b, c), orient(a, b, d));
    let (o3, o4) = (orient(c, d, a), orient(c, d, b));
    o1 * o2 < 0.0 && o3 * o4 < 0.0
}

/// Whether a pedestrian route crosses the robot route.
fn crosses_route(route: &[[f32; 2]], ped: &[[f32; 2]]) -> bool {
    route.windows(2).any(|r| {
        ped.windows(2)
            .any(|q| segments_cross(r[0], r[1], q[0], q[1]))
    })
}

// ------------------------------------------- checks shared by env1..3 ----

/// The checks every built-in must pass; returns the scenario for specific ones.
fn check_builtin(name: &str) -> Scenario {
    let s = Scenario::resolve(name).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.name, name);
    let route = &s.route.waypoints;
    assert_eq!(
        route.first(),
        route.last(),
        "{name}: route is a closed loop"
    );
    let length = s.route_length();
    assert!(
        (40.0..=120.0).contains(&length),
        "{name}: route length {length} m outside [40, 120]"
    );

    // The route is drivable free space: waypoints and samples every 0.25 m.
    let bare = world_without_small_objects(&s);
    for (i, w) in route.iter().enumerate() {
        let d = bare.distance_to_static(p(*w), 10.0);
        assert!(
            d > ROUTE_CLEARANCE,
            "{name}: waypoint {i} {w:?} only {d:.3} m from static geometry"
        );
    }
    let route_samples = samples(route, STEP);
    for q in &route_samples {
        let d = bare.distance_to_static(*q, 10.0);
        assert!(
            d > ROUTE_CLEARANCE,
            "{name}: route point ({:.2}, {:.2}) only {d:.3} m from static geometry",
            q.x,
            q.y
        );
    }
    // Chairs are near the route but never on it.
    let chairs = world_with_chairs(&s);
    for q in &route_samples {
        let d = chairs.distance_to_static(*q, 10.0);
        assert!(
            d > CHAIR_CLEARANCE,
            "{name}: route point ({:.2}, {:.2}) only {d:.3} m from a chair",
            q.x,
            q.y
        );
    }

    // Markers: near the route, facing it, in sight, at most 20 m apart.
    assert!(!s.markers.is_empty(), "{name}: has markers");
    let mut at = Vec::new();
    for m in &s.markers {
        let (d, arc, _) = project_on_path(route, p(m.position));
        assert!(
            d <= 3.0,
            "{name}: marker {} is {d:.2} m from the route",
            m.id
        );
        at.push(arc);
        let here = {
            let mut best = (f32::INFINITY, Point2::origin());
            for q in &route_samples {
                let dq = (q - p(m.position)).norm();
                if dq < best.0 {
                    best = (dq, *q);
                }
            }
            best.1
        };
        let to_route = (here - p(m.position)).normalize();
        let facing = Vector2::new(m.heading.cos(), m.heading.sin());
        assert!(
            facing.dot(&to_route) > 0.5,
            "{name}: marker {} does not face the route",
            m.id
        );
        let dist = (p(m.position) - here).norm();
        let hit = chairs.cast_ray(here, -to_route, dist, |o| {
            matches!(o.kind, ObstacleKind::Wall | ObstacleKind::Furniture)
        });
        if let Some(h) = hit {
            assert!(
                h.distance >= dist - 0.05,
                "{name}: marker {} hidden behind {} from the route",
                m.id,
                chairs.obstacles()[h.obstacle].label
            );
        }
    }
    at.sort_by(f32::total_cmp);
    for (i, a) in at.iter().enumerate() {
        let next = if i + 1 < at.len() {
            at[i + 1]
        } else {
            at[0] + length
        };
        assert!(
            next - a <= 20.0,
            "{name}: {:.1} m of route without a marker after s = {a:.1} m",
            next - a
        );
    }

    // Small-object sets: train and unseen both present, disjoint, in the way.
    let train = objects_of(&s, SmallObjectSet::Train);
    let unseen = objects_of(&s, SmallObjectSet::Unseen);
    assert!(train.len() >= 5, "{name}: {} train objects", train.len());
    assert!(unseen.len() >= 5, "{name}: {} unseen objects", unseen.len());
    for t in &train {
        assert!(t.jitter > 0.0, "{name}: train objects move per episode");
        for u in &unseen {
            assert_ne!(t.color, u.color, "{name}: a colour is in both sets");
            assert!(t.color.is_some() && u.color.is_some());
            let same_shape = match (t.shape, u.shape) {
                (ShapeSpec::Circle { radius: a, .. }, ShapeSpec::Circle { radius: b, .. }) => {
                    (a - b).abs() < 0.01
                }
                (ShapeSpec::Box { size: a, .. }, ShapeSpec::Box { size: b, .. }) => {
                    (a[0] - b[0]).abs() < 0.01 && (a[1] - b[1]).abs() < 0.01
                }
                _ => false,
            };
            assert!(!same_shape, "{name}: a footprint is in both sets");
            let gap = (p(t.shape.center()) - p(u.shape.center())).norm();
            assert!(gap > 0.5, "{name}: train and unseen objects at one place");
        }
    }
    for o in train.iter().chain(unseen.iter()) {
        let c = p(o.shape.center());
        let (d, arc, _) = project_on_path(route, c);
        assert!(
            d - extent(&o.shape) < 0.3,
            "{name}: object at {:?} is not in the robot's way ({d:.2} m off the route)",
            o.shape.center()
        );
        // A robot (0.3 m) can pass it on at least one side.
        let dir = direction_at(route, arc);
        let normal = Vector2::new(-dir.y, dir.x);
        let passable = [1.0f32, -1.0].iter().any(|side| {
            let lane = c + normal * (*side * (extent(&o.shape) + 0.35));
            chairs.distance_to_static(lane, 10.0) > 0.35
        });
        assert!(
            passable,
            "{name}: no way around the object at {:?}",
            o.shape.center()
        );
    }

    // Distinct floor regions, and the route visits several of them.
    assert!(s.floors.len() >= 4, "{name}: floor regions");
    for (i, a) in s.floors.iter().enumerate() {
        for b in &s.floors[i + 1..] {
            assert_ne!(a.color, b.color, "{name}: two floor regions share a colour");
        }
    }
    let mut visited: Vec<[u8; 3]> = route_samples
        .iter()
        .filter_map(|q| bare.floor_at(q).map(|f| f.color))
        .collect();
    visited.sort_unstable();
    visited.dedup();
    assert!(
        visited.len() >= 3,
        "{name}: the route sees {} floor regions",
        visited.len()
    );
    assert!(
        s.floors.iter().any(|f| f.uneven),
        "{name}: has an uneven mat"
    );

    // Pedestrians walk in free space.
    for (i, ped) in s.pedestrians.iter().enumerate() {
        for q in samples(&ped.route, STEP) {
            let d = chairs.distance_to_static(q, 10.0);
            assert!(
                d > PEDESTRIAN_CLEARANCE,
                "{name}: pedestrians[{i}] passes ({:.2}, {:.2}) only {d:.3} m from an obstacle",
                q.x,
                q.y
            );
        }
    }

    // Walls: some carry a given look, the others are seeded.
    assert!(s.walls.iter().any(|w| w.appearance.is_some()));
    assert!(s.walls.iter().any(|w| w.appearance.is_none()));

    // The file survives a round trip through the serialiser.
    let again = Scenario::from_toml_str(&s.to_toml_string(), name).expect("round trip");
    assert_eq!(again, s);
    s
}

/// Whether a glass wall is within `r` of `q`.
fn glass_within(w: &StaticWorld, q: Point2<f32>, r: f32) -> bool {
    let mut near = Vec::new();
    w.overlapping_disc(q, r, &mut near);
    near.iter()
        .any(|i| w.obstacles()[*i].kind == ObstacleKind::Glass)
}

fn count_kind(w: &StaticWorld, kind: ObstacleKind) -> usize {
    w.obstacles().iter().filter(|o| o.kind == kind).count()
}

#[test]
fn env1_cafe_entrance_is_complete_and_drivable() {
    let s = check_builtin("env1");
    let w = world_with_chairs(&s);
    assert!(s.glass.len() >= 6, "glass walls: {}", s.glass.len());
    assert!(
        count_kind(&w, ObstacleKind::Chair) >= 12,
        "thin-legged chairs"
    );
    assert!(s.furniture.len() >= 8, "tables and furniture");
    let peds = pedestrian_count(&s);
    assert!((10..=16).contains(&peds), "pedestrians: {peds}");
    let crossing = s
        .pedestrians
        .iter()
        .filter(|p| crosses_route(&s.route.waypoints, &p.route))
        .count();
    assert!(
        crossing >= 2,
        "pedestrian streams crossing the route: {crossing}"
    );
    assert!(s.pedestrians.iter().any(|p| p.repeat.is_some()));
    // The rubber mat lies across the route.
    let on_mat = samples(&s.route.waypoints, STEP)
        .iter()
        .filter(|q| w.is_uneven(q))
        .count();
    assert!(on_mat >= 4, "route samples on the mat: {on_mat}");
    // Glass crosses near the route (storefront, café partitions).
    let near_glass = samples(&s.route.waypoints, STEP)
        .iter()
        .filter(|q| glass_within(&w, **q, 1.5))
        .count();
    assert!(
        near_glass >= 20,
        "route samples within 1.5 m of glass: {near_glass}"
    );
}

#[test]
fn env2_office_hall_has_heavy_crossing_traffic() {
    let s = check_builtin("env2");
    let peds = pedestrian_count(&s);
    assert!((16..=24).contains(&peds), "pedestrians: {peds}");
    let crossing: u32 = s
        .pedestrians
        .iter()
        .filter(|p| crosses_route(&s.route.waypoints, &p.route))
        .map(|p| p.repeat.map_or(1, |r| r.count))
        .sum();
    assert!(crossing >= 10, "pedestrians crossing the route: {crossing}");
    assert!((1..=4).contains(&s.glass.len()), "few glass elements");
    assert!(s.furniture.len() >= 6, "desk, gates, benches");
}

#[test]
fn env3_corridors_are_narrow_with_glass_and_few_pedestrians() {
    let s = check_builtin("env3");
    let peds = pedestrian_count(&s);
    assert!((3..=6).contains(&peds), "pedestrians: {peds}");
    assert!(!s.glass.is_empty());
    // Free corridor width at corridor route points: distance to the nearest
    // surface on each side, measured perpendicular to the route.
    let bare = world_without_small_objects(&s);
    let route = &s.route.waypoints;
    let mut narrow = 0;
    for q in samples(route, 1.0) {
        let (_, arc, _) = project_on_path(route, q);
        let dir = direction_at(route, arc);
        let normal = Vector2::new(-dir.y, dir.x);
        let left = bare.cast_ray(q, normal, 5.0, |_| true).map(|h| h.distance);
        let right = bare.cast_ray(q, -normal, 5.0, |_| true).map(|h| h.distance);
        if let (Some(l), Some(r)) = (left, right)
            && l + r <= 2.2
        {
            assert!(l + r >= 1.6, "corridor narrower than 1.6 m at {q:?}");
            narrow += 1;
        }
    }
    assert!(
        narrow >= 40,
        "metres of route in 1.6–2.2 m corridors: {narrow}"
    );
    // Glass lines part of the corridors.
    let w = world_with_chairs(&s);
    let along_glass = samples(route, 1.0)
        .iter()
        .filter(|q| glass_within(&w, **q, 1.2))
        .count();
    assert!(
        along_glass >= 10,
        "metres of corridor along glass: {along_glass}"
    );
    assert!(count_kind(&w, ObstacleKind::Chair) >= 12, "desk chairs");
}

// ------------------------------------------- files with mistakes ----

#[test]
fn base_scenario_is_valid() {
    let s = Scenario::from_toml_str(BASE, "base").expect("valid");
    assert_eq!(s.route_length(), 24.0);
    assert_eq!(s.markers.len(), 2);
}

#[test]
fn unknown_field_is_named() {
    let text = BASE.replace("radius = 0.2", "radiu = 0.2");
    let msg = refuse(&text);
    assert!(msg.contains("radiu"), "{msg}");
    assert!(msg.contains("unknown field"), "{msg}");

    let text = BASE.replace("name = \"test\"", "name = \"test\"\ncolour = 3");
    let msg = refuse(&text);
    assert!(msg.contains("unknown field `colour`"), "{msg}");
}

#[test]
fn negative_radius_is_named() {
    let text = BASE.replace("radius = 0.2", "radius = -0.2");
    let msg = refuse(&text);
    assert!(msg.contains("small_objects[0].shape.radius"), "{msg}");
    assert!(msg.contains("-0.2"), "{msg}");
}

#[test]
fn route_through_a_wall_names_the_segment_and_the_wall() {
    let text = BASE.replace(
        "[8.0, 2.0], [8.0, 8.0]",
        "[8.0, 2.0], [12.0, 5.0], [8.0, 8.0]",
    );
    let msg = refuse(&text);
    assert!(msg.contains("route.waypoints[1..2]"), "{msg}");
    assert!(msg.contains("walls[0]"), "{msg}");
}

#[test]
fn route_through_furniture_is_refused() {
    let text = BASE.replace(
        "[2.0, 8.0], [2.0, 2.0]",
        "[2.0, 8.0], [5.0, 5.0], [2.0, 2.0]",
    );
    let msg = refuse(&text);
    assert!(msg.contains("route.waypoints[3..4]"), "{msg}");
    assert!(msg.contains("furniture[0]"), "{msg}");
}

#[test]
fn open_route_is_refused() {
    let text = BASE.replace("[2.0, 8.0], [2.0, 2.0]]", "[2.0, 8.0], [2.0, 3.0]]");
    let msg = refuse(&text);
    assert!(msg.contains("route.waypoints"), "{msg}");
    assert!(msg.contains("closed loop"), "{msg}");
}

#[test]
fn bad_height_is_named() {
    let text = BASE.replace("size = [1.0, 1.0] }", "size = [1.0, 1.0] }\nheight = 1.5");
    let msg = refuse(&text);
    assert!(msg.contains("furniture[0].height"), "{msg}");
    assert!(msg.contains("1.5"), "{msg}");

    let text = BASE.replace("set = \"train\"", "set = \"train\"\nheight = 0.9");
    let msg = refuse(&text);
    assert!(msg.contains("small_objects[0].height"), "{msg}");
}

#[test]
fn duplicate_marker_id_is_named() {
    let text = BASE.replace("id = 2", "id = 1");
    let msg = refuse(&text);
    assert!(msg.contains("markers[1].id"), "{msg}");
    assert!(msg.contains("duplicate marker id 1"), "{msg}");
}

#[test]
fn bad_pedestrian_speed_is_named() {
    let text = BASE.replace("speed = 1.2", "speed = 3.0");
    let msg = refuse(&text);
    assert!(msg.contains("pedestrians[0].speed"), "{msg}");
    assert!(msg.contains("[0.8, 1.4] m/s"), "{msg}");
}

#[test]
fn pedestrian_route_through_a_wall_is_refused() {
    let text = BASE.replace("[[1.0, 1.0], [9.0, 1.0]]", "[[1.0, 1.0], [11.0, 1.0]]");
    let msg = refuse(&text);
    assert!(msg.contains("pedestrians[0].route[0..1]"), "{msg}");
}

#[test]
fn unknown_small_object_set_is_refused() {
    let text = BASE.replace("set = \"train\"", "set = \"eval\"");
    let msg = refuse(&text);
    assert!(msg.contains("eval"), "{msg}");
}

#[test]
fn documented_example_loads() {
    let doc = include_str!("../../../docs/formats/scenario.md");
    let start = doc
        .find("```toml\nname = \"two-rooms\"")
        .expect("example in the doc")
        + 8;
    let end = start + doc[start..].find("```").expect("end of the example");
    let s = Scenario::from_toml_str(&doc[start..end], "scenario.md").expect("valid example");
    assert_eq!(s.name, "two-rooms");
    assert_eq!(s.route_length(), 24.0);
    let bare = world_without_small_objects(&s);
    for q in samples(&s.route.waypoints, STEP) {
        assert!(bare.distance_to_static(q, 10.0) > 0.6, "{q:?}");
    }
    assert!(
        samples(&s.route.waypoints, STEP)
            .iter()
            .any(|q| bare.is_uneven(q))
    );
}

#[test]
fn json_scenario_loads() {
    let json = r#"{
        "name": "json-room",
        "walls": [{ "points": [[0, 0], [8, 0], [8, 6], [0, 6]], "closed": true }],
        "glass": [{ "points": [[4, 2], [4, 4]] }],
        "small_objects": [
            { "shape": { "type": "box", "center": [2, 1], "size": [0.3, 0.3] }, "set": "unseen" }
        ],
        "floors": [{ "polygon": [[0, 0], [8, 0], [8, 6]], "color": [10, 20, 30], "uneven": true }],
        "route": { "waypoints": [[1, 1], [7, 1], [7, 5], [1, 5], [1, 1]] }
    }"#;
    let s = Scenario::from_json_str(json, "room.json").expect("valid JSON scenario");
    assert_eq!(s.name, "json-room");
    assert_eq!(s.route_length(), 20.0);
    assert_eq!(s.small_objects[0].set, SmallObjectSet::Unseen);
    assert!(s.floors[0].uneven);

    let bad = json.replace("\"closed\"", "\"close\"");
    let msg = Scenario::from_json_str(&bad, "room.json")
        .expect_err("unknown field")
        .to_string();
    assert!(msg.contains("unknown field `close`"), "{msg}");
}

#[test]
fn scenario_files_load_from_disk() {
    let dir = std::env::temp_dir().join(format!("selfi-scenario-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let toml_path = dir.join("room.toml");
    std::fs::write(&toml_path, BASE).expect("write");
    let s = Scenario::resolve(toml_path.to_str().expect("utf-8 path")).expect("loads");
    assert_eq!(s.name, "test");
    let json_path = dir.join("room.json");
    std::fs::write(&json_path, serde_json::to_string(&s).expect("json")).expect("write");
    assert_eq!(Scenario::load(&json_path).expect("loads"), s);
    std::fs::remove_dir_all(&dir).expect("clean up");
}

#[test]
fn resolve_finds_builtins_and_lists_them_otherwise() {
    for name in ["env1", "env2", "env3"] {
        let s = Scenario::resolve(name).expect("built-in");
        assert_eq!(s.name, name);
        assert!(Scenario::builtin_source(name).is_some());
    }
    let err = Scenario::resolve("nope").expect_err("unknown");
    assert!(matches!(err.kind, ScenarioErrorKind::Unknown { .. }));
    let msg = err.to_string();
    assert!(msg.contains("nope"), "{msg}");
    assert!(msg.contains("env1, env2, env3"), "{msg}");
}

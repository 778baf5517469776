//! The building generator: every building is valid and drivable, the same
//! seed gives the same building, and bad configurations name their field.

mod common;

use common::route_geometry::{
    CHAIR_CLEARANCE, PEDESTRIAN_CLEARANCE, ROUTE_CLEARANCE, extent, p, project_on_path, samples,
};
use nalgebra::Vector2;
use proptest::prelude::*;
use selfi_sim::procedural::{
    Interval, ProceduralConfig, TRAIN_SMALL_OBJECT_COLORS, generate_building, try_generate_building,
};
use selfi_sim::scenario::{ObstacleSet, Scenario, SmallObjectSet};
use selfi_sim::world::{ObstacleKind, StaticWorld};

/// Everything a generated building must satisfy; `label` names it in failures.
fn check_building(s: &Scenario, label: &str) {
    s.validate(label)
        .unwrap_or_else(|e| panic!("{label}: invalid: {e}"));
    let route = &s.route.waypoints;
    assert_eq!(route.first(), route.last(), "{label}: closed loop");
    let length = s.route_length();
    assert!(
        (40.0..=120.0).contains(&length),
        "{label}: lap {length} m outside [40, 120]"
    );

    // Drivable: waypoints and samples every 0.25 m, ignoring small objects.
    let mut bare = s.clone();
    bare.small_objects.clear();
    let bare = StaticWorld::build(&bare, ObstacleSet::None, 0);
    let chairs = StaticWorld::build(s, ObstacleSet::None, 0);
    for q in route.iter().map(|w| p(*w)).chain(samples(route, 0.25)) {
        let d = bare.distance_to_static(q, 10.0);
        assert!(
            d > ROUTE_CLEARANCE,
            "{label}: route point ({:.2}, {:.2}) {d:.3} m from static geometry",
            q.x,
            q.y
        );
        let d = chairs.distance_to_static(q, 10.0);
        assert!(
            d > CHAIR_CLEARANCE,
            "{label}: route point ({:.2}, {:.2}) {d:.3} m from a chair",
            q.x,
            q.y
        );
    }

    // Markers: within 3 m, facing the route, never more than 20 m apart.
    let mut at: Vec<f32> = s
        .markers
        .iter()
        .map(|m| {
            let (d, arc, _) = project_on_path(route, p(m.position));
            assert!(d <= 3.0, "{label}: marker {} {d:.2} m from the route", m.id);
            arc
        })
        .collect();
    assert!(!at.is_empty(), "{label}: has markers");
    at.sort_by(f32::total_cmp);
    for (i, a) in at.iter().enumerate() {
        let next = at.get(i + 1).copied().unwrap_or(at[0] + length);
        assert!(
            next - a <= 20.0,
            "{label}: {:.1} m of route without a marker after s = {a:.1}",
            next - a
        );
    }
    let mut ids: Vec<u32> = s.markers.iter().map(|m| m.id).collect();
    ids.dedup();
    assert_eq!(ids.len(), s.markers.len());

    // Small objects: train set only, in train colours, on the route, passable.
    for o in &s.small_objects {
        match o.set {
            SmallObjectSet::Always => assert!(o.thin_legged, "{label}: always-set chairs"),
            SmallObjectSet::Train => {
                let color = o.color.expect("train objects have a colour");
                assert!(
                    TRAIN_SMALL_OBJECT_COLORS.contains(&color),
                    "{label}: {color:?}"
                );
                let c = p(o.shape.center());
                let (d, _, dir) = project_on_path(route, c);
                assert!(d - extent(&o.shape) < 0.3, "{label}: object off the route");
                let normal = Vector2::new(-dir.y, dir.x);
                let passable = [1.0f32, -1.0].iter().any(|side| {
                    let lane = c + normal * (*side * (extent(&o.shape) + 0.35));
                    chairs.distance_to_static(lane, 10.0) > 0.35
                });
                assert!(passable, "{label}: no way around {:?}", o.shape.center());
            }
            SmallObjectSet::Unseen => panic!("{label}: the generator never places unseen objects"),
        }
    }

    // Pedestrians: 0–20, walking in free space.
    let people: u32 = s
        .pedestrians
        .iter()
        .map(|p| p.repeat.map_or(1, |r| r.count))
        .sum();
    assert!(people <= 20, "{label}: {people} pedestrians");
    for (i, ped) in s.pedestrians.iter().enumerate() {
        for q in samples(&ped.route, 0.25) {
            let d = chairs.distance_to_static(q, 10.0);
            assert!(
                d > PEDESTRIAN_CLEARANCE,
                "{label}: pedestrians[{i}] at ({:.2}, {:.2}) {d:.3} m from an obstacle",
                q.x,
                q.y
            );
        }
    }

    // Floors: distinct colours; at least one uneven mat on the route.
    for (i, a) in s.floors.iter().enumerate() {
        for b in &s.floors[i + 1..] {
            assert_ne!(a.color, b.color, "{label}: floor colours repeat");
        }
    }
    let on_mat = samples(route, 0.25).iter().any(|q| bare.is_uneven(q));
    assert!(on_mat, "{label}: the route crosses a mat");

    // It survives the loader.
    let again = Scenario::from_toml_str(&s.to_toml_string(), label).expect("round trip");
    assert_eq!(&again, s);
}

#[test]
fn fifty_buildings_are_valid_and_drivable() {
    let cfg = ProceduralConfig::default();
    let mut with_glass = 0;
    let mut with_corridor_walls = 0;
    let mut chairs = 0;
    for seed in 0..50 {
        let s = generate_building(&cfg, seed);
        check_building(&s, &format!("seed {seed}"));
        if !s.glass.is_empty() {
            with_glass += 1;
        }
        if s.description.contains("corridor band") && !s.description.contains(" 0 corridor") {
            with_corridor_walls += 1;
        }
        let w = StaticWorld::build(&s, ObstacleSet::None, 0);
        chairs += w
            .obstacles()
            .iter()
            .filter(|o| o.kind == ObstacleKind::Chair)
            .count();
    }
    assert!(with_glass >= 35, "buildings with glass: {with_glass}/50");
    assert!(
        with_corridor_walls >= 20,
        "buildings with corridors: {with_corridor_walls}/50"
    );
    assert!(
        chairs >= 100,
        "thin-legged chairs in 50 buildings: {chairs}"
    );
}

#[test]
fn same_seed_gives_the_same_building_and_seeds_differ() {
    let cfg = ProceduralConfig::default();
    let a = generate_building(&cfg, 7);
    let b = generate_building(&cfg, 7);
    assert_eq!(a, b);
    assert_eq!(a.to_toml_string(), b.to_toml_string());
    let c = generate_building(&cfg, 8);
    assert_ne!(a.route, c.route);
    assert_ne!(a.walls, c.walls);
    assert_eq!(a.name, "procedural-7");
}

#[test]
fn never_reproduces_an_evaluation_building() {
    let cfg = ProceduralConfig::default();
    let evaluation: Vec<Scenario> = ["env1", "env2", "env3"]
        .iter()
        .map(|n| Scenario::resolve(n).expect("built-in"))
        .collect();
    for seed in 0..20 {
        let s = generate_building(&cfg, seed);
        for e in &evaluation {
            assert_ne!(s.walls, e.walls);
            assert_ne!(s.route, e.route);
        }
    }
    // The evaluation buildings' unseen objects never look like training objects.
    for e in &evaluation {
        for o in &e.small_objects {
            let color = o.color.unwrap_or([0, 0, 0]);
            match o.set {
                SmallObjectSet::Unseen => assert!(
                    !TRAIN_SMALL_OBJECT_COLORS.contains(&color),
                    "{}: unseen object in a training colour",
                    e.name
                ),
                SmallObjectSet::Train => assert!(
                    TRAIN_SMALL_OBJECT_COLORS.contains(&color),
                    "{}: training object in another colour",
                    e.name
                ),
                SmallObjectSet::Always => {}
            }
        }
    }
}

#[test]
fn counts_follow_the_config() {
    let cfg = ProceduralConfig {
        pedestrians: Interval::new(20, 20),
        mats: Interval::new(2, 2),
        glass_partitions: Interval::new(0, 0),
        glass_wall_probability: 0.0,
        lap_length: Interval::new(40.0, 60.0),
        ..ProceduralConfig::default()
    };
    for seed in 0..10 {
        let s = generate_building(&cfg, seed);
        check_building(&s, &format!("seed {seed}"));
        let people: u32 = s
            .pedestrians
            .iter()
            .map(|p| p.repeat.map_or(1, |r| r.count))
            .sum();
        assert_eq!(people, 20);
        assert!(s.glass.is_empty());
        assert_eq!(s.floors.iter().filter(|f| f.uneven).count(), 2);
        assert!(s.route_length() <= 60.0);
    }
}

#[test]
fn straight_routes_without_wander_are_valid() {
    let cfg = ProceduralConfig {
        route_wander: 0.0,
        corridor_probability: 1.0,
        pedestrians: Interval::new(0, 0),
        ..ProceduralConfig::default()
    };
    for seed in 0..10 {
        let s = generate_building(&cfg, seed);
        check_building(&s, &format!("seed {seed}"));
        assert!(s.pedestrians.is_empty());
    }
}

#[test]
fn default_config_is_valid_and_round_trips() {
    let cfg = ProceduralConfig::default();
    cfg.validate().expect("default is valid");
    let text = toml::to_string(&cfg).expect("serialise");
    let back: ProceduralConfig = toml::from_str(&text).expect("parse");
    assert_eq!(back, cfg);
    let partial: ProceduralConfig = toml::from_str("marker_spacing = 12.0").expect("parse");
    assert_eq!(partial.marker_spacing, 12.0);
    assert_eq!(partial.rows, cfg.rows);
    let err = toml::from_str::<ProceduralConfig>("marker_spacin = 12.0").expect_err("unknown");
    assert!(err.to_string().contains("marker_spacin"), "{err}");
}

#[test]
fn bad_configs_name_the_field() {
    let bad = |f: &dyn Fn(&mut ProceduralConfig), field: &str| {
        let mut cfg = ProceduralConfig::default();
        f(&mut cfg);
        let err = cfg.validate().expect_err("must be refused");
        assert_eq!(err.field, field, "{err}");
        assert!(err.to_string().contains(field), "{err}");
        let again = try_generate_building(&cfg, 0).expect_err("refused");
        assert_eq!(again, err);
    };
    bad(&|c| c.columns = Interval::new(1, 3), "columns.min");
    bad(&|c| c.rows = Interval::new(3, 2), "rows.max");
    bad(
        &|c| c.corridor_width = Interval::new(0.8, 2.0),
        "corridor_width.min",
    );
    bad(&|c| c.room_size = Interval::new(2.0, 6.0), "room_size.min");
    bad(
        &|c| c.door_width = Interval::new(0.9, 1.5),
        "door_width.min",
    );
    bad(&|c| c.wall_thickness = 0.0, "wall_thickness");
    bad(&|c| c.corridor_probability = 1.5, "corridor_probability");
    bad(
        &|c| c.glass_wall_probability = -0.1,
        "glass_wall_probability",
    );
    bad(&|c| c.route_wander = f32::NAN, "route_wander");
    bad(&|c| c.small_object_jitter = 3.0, "small_object_jitter");
    bad(&|c| c.marker_spacing = 0.5, "marker_spacing");
    bad(&|c| c.pedestrians = Interval::new(5, 2), "pedestrians.max");
    bad(
        &|c| c.lap_length = Interval::new(900.0, 950.0),
        "lap_length",
    );
    bad(
        &|c| c.lap_length = Interval::new(60.0, 60.5),
        "lap_length.max",
    );
}

#[test]
#[should_panic(expected = "columns.min")]
fn generate_building_panics_on_a_bad_config() {
    let cfg = ProceduralConfig {
        columns: Interval::new(0, 3),
        ..ProceduralConfig::default()
    };
    generate_building(&cfg, 1);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn any_seed_gives_a_valid_drivable_building(seed in any::<u64>()) {
        let s = generate_building(&ProceduralConfig::default(), seed);
        check_building(&s, &format!("seed {seed}"));
    }
}

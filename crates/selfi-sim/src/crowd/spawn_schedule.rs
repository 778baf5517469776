//! The spawn schedule: scenario pedestrian specs expanded into individual
//! pedestrians with identities, spawn times, speeds and clothing colours.

use nalgebra::Point2;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::crowd_config::CrowdConfig;
use crate::scenario::{PedestrianMode, Scenario};

/// One pedestrian to be spawned.
#[derive(Debug, Clone, PartialEq)]
pub struct PedestrianPlan {
    /// Stable identity: position in the expansion order of the scenario's
    /// `pedestrians` list (a stream of `count` people takes `count` ids).
    pub id: u32,
    /// Earliest spawn time after reset (s); the spawn waits while the entry
    /// point is occupied.
    pub spawn_time: f32,
    /// Preferred walking speed (m/s).
    pub speed: f32,
    /// Clothing colour (sRGB).
    pub color: [u8; 3],
    /// Route waypoints (m).
    pub route: Vec<Point2<f32>>,
    /// Walking mode.
    pub mode: PedestrianMode,
    /// Pause at the route ends (s).
    pub dwell: f32,
    /// Ignores the robot until noticing it within
    /// [`CrowdConfig::notice_distance`].
    pub inattentive: bool,
}

/// Clothing palette (sRGB): muted everyday colours and a few bright ones.
const CLOTHING: [[u8; 3]; 12] = [
    [40, 48, 70],
    [120, 30, 35],
    [35, 90, 50],
    [200, 190, 170],
    [70, 70, 75],
    [150, 110, 60],
    [30, 30, 30],
    [210, 80, 40],
    [60, 110, 170],
    [230, 200, 60],
    [140, 60, 130],
    [235, 235, 235],
];

/// Expand the scenario's pedestrian specs. Every pedestrian draws its speed and
/// colour from `rng` in id order, whether or not the spec fixes the speed, so
/// that editing one spec's speed does not change anybody else's draws.
/// Whether they are inattentive comes from one uniform draw each, in id
/// order, from the separate `attention_rng` (below
/// [`CrowdConfig::inattentive_share`]): the speeds and colours do not depend
/// on the share, and a larger share with the same seed only adds
/// inattentive people.
pub fn spawn_schedule(
    scenario: &Scenario,
    config: &CrowdConfig,
    rng: &mut ChaCha8Rng,
    attention_rng: &mut ChaCha8Rng,
) -> Vec<PedestrianPlan> {
    let mut plans = Vec::new();
    let mut id = 0u32;
    for spec in &scenario.pedestrians {
        let (count, interval) = spec.repeat.map_or((1, 0.0), |r| (r.count, r.interval));
        let route: Vec<Point2<f32>> = spec.route.iter().map(|p| Point2::new(p[0], p[1])).collect();
        for k in 0..count {
            let drawn = rng.random_range(config.speed_min..=config.speed_max);
            let base = CLOTHING[rng.random_range(0..CLOTHING.len())];
            let shade: f32 = rng.random_range(0.8..1.2);
            let color = base.map(|c| (f32::from(c) * shade).clamp(0.0, 255.0) as u8);
            let attention: f32 = attention_rng.random();
            plans.push(PedestrianPlan {
                id,
                spawn_time: spec.spawn_time + k as f32 * interval,
                speed: spec.speed.unwrap_or(drawn),
                color,
                route: route.clone(),
                mode: spec.mode,
                dwell: spec.dwell,
                inattentive: attention < config.inattentive_share,
            });
            id += 1;
        }
    }
    plans.sort_by(|a, b| a.spawn_time.total_cmp(&b.spawn_time).then(a.id.cmp(&b.id)));
    plans
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{PedestrianSpec, RepeatSpec, RouteSpec};
    use rand::SeedableRng;

    fn scenario(peds: Vec<PedestrianSpec>) -> Scenario {
        Scenario {
            name: "t".into(),
            description: String::new(),
            appearance_seed: 0,
            walls: vec![],
            glass: vec![],
            furniture: vec![],
            small_objects: vec![],
            floors: vec![],
            markers: vec![],
            route: RouteSpec {
                waypoints: vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 0.0]],
            },
            pedestrians: peds,
        }
    }

    fn spec(speed: Option<f32>, repeat: Option<RepeatSpec>, spawn_time: f32) -> PedestrianSpec {
        PedestrianSpec {
            route: vec![[0.0, 0.0], [4.0, 0.0]],
            spawn_time,
            speed,
            mode: PedestrianMode::PingPong,
            dwell: 0.0,
            repeat,
        }
    }

    #[test]
    fn streams_expand_with_intervals_and_ids() {
        let s = scenario(vec![
            spec(
                None,
                Some(RepeatSpec {
                    count: 3,
                    interval: 2.0,
                }),
                1.0,
            ),
            spec(Some(1.0), None, 0.5),
        ]);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut attention = ChaCha8Rng::seed_from_u64(4);
        let plans = spawn_schedule(&s, &CrowdConfig::default(), &mut rng, &mut attention);
        let times: Vec<(u32, f32)> = plans.iter().map(|p| (p.id, p.spawn_time)).collect();
        assert_eq!(times, vec![(3, 0.5), (0, 1.0), (1, 3.0), (2, 5.0)]);
        assert_eq!(plans[0].speed, 1.0);
        for p in &plans[1..] {
            assert!((0.8..=1.4).contains(&p.speed));
        }
    }

    #[test]
    fn fixing_one_speed_keeps_the_other_draws() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let a = spawn_schedule(
            &scenario(vec![spec(None, None, 0.0), spec(None, None, 0.0)]),
            &CrowdConfig::default(),
            &mut rng,
            &mut ChaCha8Rng::seed_from_u64(10),
        );
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let b = spawn_schedule(
            &scenario(vec![spec(Some(1.3), None, 0.0), spec(None, None, 0.0)]),
            &CrowdConfig::default(),
            &mut rng,
            &mut ChaCha8Rng::seed_from_u64(10),
        );
        assert_eq!(a[1].speed, b[1].speed);
        assert_eq!(a[1].color, b[1].color);
        assert_ne!(a[0].speed, b[0].speed);
    }

    #[test]
    fn the_inattentive_share_changes_nothing_else_and_only_adds_people() {
        let s = scenario(vec![spec(
            None,
            Some(RepeatSpec {
                count: 40,
                interval: 1.0,
            }),
            0.0,
        )]);
        let plans = |share: f32| {
            let config = CrowdConfig {
                inattentive_share: share,
                ..CrowdConfig::default()
            };
            spawn_schedule(
                &s,
                &config,
                &mut ChaCha8Rng::seed_from_u64(5),
                &mut ChaCha8Rng::seed_from_u64(6),
            )
        };
        let (none, some, more, all) = (plans(0.0), plans(0.3), plans(0.6), plans(1.0));
        assert!(none.iter().all(|p| !p.inattentive));
        assert!(all.iter().all(|p| p.inattentive));
        let count = |v: &[PedestrianPlan]| v.iter().filter(|p| p.inattentive).count();
        assert!((4..=20).contains(&count(&some)), "{}", count(&some));
        for (((a, b), c), d) in none.iter().zip(&some).zip(&more).zip(&all) {
            assert_eq!((a.speed, a.color), (b.speed, b.color));
            assert_eq!((a.speed, a.color), (d.speed, d.color));
            assert!(!b.inattentive || c.inattentive, "nested sets");
        }
    }
}

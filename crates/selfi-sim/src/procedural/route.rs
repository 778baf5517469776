//! The robot's closed route through the ring: crossings, wander points,
//! chamfered corners, and the lap length it must fit.

use nalgebra::{Point2, Vector2};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::config::ProceduralConfig;
use super::geometry::{Xy, dist, path_length};
use super::layout::{Cell, Layout, Rect};
use super::passage::{Passage, passages};

/// A route point, remembering the safe rectangle of the corner it turns in.
#[derive(Debug, Clone, Copy)]
pub(super) struct RoutePoint {
    pub(super) p: Xy,
    pub(super) corner: Option<Rect>,
}

/// The closed route through the ring (last point = first).
///
/// `wander_points[k]` is an optional extra point in the k-th ring cell when
/// the route goes straight through it.
pub(super) fn route_through(
    layout: &Layout,
    ring: &[Cell],
    passages: &[Passage],
    wander_points: &[Option<Xy>],
) -> Vec<Xy> {
    let n = ring.len();
    let mut pts: Vec<RoutePoint> = Vec::new();
    let plain = |p: Xy| RoutePoint { p, corner: None };
    for k in 0..n {
        let pin = &passages[(k + n - 1) % n];
        let pout = &passages[k];
        if pin.side == pout.side {
            // Straight through (entered from the side opposite the exit).
            if let Some(p) = wander_points[k] {
                pts.push(plain(p));
            }
        } else {
            // Turn inside the cell: go on the entry's perpendicular to where it
            // meets the exit's perpendicular.
            let q = if pin.side.is_vertical() {
                [pout.at, pin.at]
            } else {
                [pin.at, pout.at]
            };
            pts.push(RoutePoint {
                p: q,
                corner: Some(layout.safe(ring[k])),
            });
        }
        pts.extend(pout.crossing().into_iter().map(plain));
    }
    simplify(&mut pts);
    chamfer(&mut pts);
    let mut route: Vec<Xy> = pts.iter().map(|r| r.p).collect();
    dedup(&mut route);
    route.push(route[0]);
    route
}

/// Drop (cyclically) points that repeat their predecessor or lie on the line
/// through their neighbours; the remaining path covers the same lines.
pub(super) fn simplify(pts: &mut Vec<RoutePoint>) {
    let mut changed = true;
    while changed && pts.len() > 3 {
        changed = false;
        let m = pts.len();
        for k in 0..m {
            let a = Point2::from(pts[(k + m - 1) % m].p);
            let b = Point2::from(pts[k].p);
            let c = Point2::from(pts[(k + 1) % m].p);
            let (ab, bc) = (b - a, c - b);
            let cross = ab.x * bc.y - ab.y * bc.x;
            if ab.norm() < 1e-2 || cross.abs() <= 1e-4 * ab.norm() * bc.norm() {
                pts.remove(k);
                changed = true;
                break;
            }
        }
    }
}

/// Cut each corner turn diagonally, staying inside the corner's safe rectangle.
pub(super) fn chamfer(pts: &mut Vec<RoutePoint>) {
    let mut k = 0;
    while k < pts.len() {
        let m = pts.len();
        if let Some(safe) = pts[k].corner {
            let q = Point2::from(pts[k].p);
            let a = Point2::from(pts[(k + m - 1) % m].p);
            let c = Point2::from(pts[(k + 1) % m].p);
            let (ua, uc) = ((a - q).normalize(), (c - q).normalize());
            let room = |u: Vector2<f32>| {
                let mut t = f32::INFINITY;
                for axis in 0..2 {
                    if u[axis] > 1e-6 {
                        t = t.min((safe.max[axis] - q[axis]) / u[axis]);
                    } else if u[axis] < -1e-6 {
                        t = t.min((safe.min[axis] - q[axis]) / u[axis]);
                    }
                }
                t.max(0.0)
            };
            let cut = (0.5 * (a - q).norm())
                .min(0.5 * (c - q).norm())
                .min(room(ua))
                .min(room(uc))
                .min(1.0);
            if cut > 0.05 {
                let p1 = q + ua * cut;
                let p2 = q + uc * cut;
                pts[k] = RoutePoint {
                    p: [p1.x, p1.y],
                    corner: None,
                };
                pts.insert(
                    k + 1,
                    RoutePoint {
                        p: [p2.x, p2.y],
                        corner: None,
                    },
                );
                k += 1;
            } else {
                pts[k].corner = None;
            }
        }
        k += 1;
    }
}

pub(super) fn dedup(route: &mut Vec<Xy>) {
    route.dedup_by(|b, a| dist(*a, *b) < 1e-2);
    while route.len() > 1 && dist(route[0], route[route.len() - 1]) < 1e-2 {
        route.pop();
    }
}

/// Lap length of the route with centred crossings and no wander (m).
pub(super) fn straight_lap_length(cfg: &ProceduralConfig, layout: &Layout) -> f32 {
    let ring = layout.ring();
    let ps = passages(cfg, layout, &ring, None, 0.0);
    path_length(&route_through(layout, &ring, &ps, &vec![None; ring.len()]))
}

/// Orient the ring, place the crossings and the wander points; the wander is
/// halved until the lap fits `lap_length` (the straight lap always does).
pub(super) fn plan_route(
    cfg: &ProceduralConfig,
    layout: &Layout,
    rng: &mut ChaCha8Rng,
) -> (Vec<Cell>, Vec<Passage>, Vec<Xy>) {
    let mut ring = layout.ring();
    if rng.random_bool(0.5) {
        ring.reverse();
    }
    let start = rng.random_range(0..ring.len());
    ring.rotate_left(start);
    let mut last = None;
    for wander in [1.0, 0.5, 0.25, 0.0].map(|f| f * cfg.route_wander) {
        let ps = passages(cfg, layout, &ring, Some(rng), wander);
        let n = ring.len();
        let wander_points: Vec<Option<Xy>> = (0..n)
            .map(|k| {
                let (pin, pout) = (&ps[(k + n - 1) % n], &ps[k]);
                let safe = layout.safe(ring[k]);
                let travel = if pout.side.is_vertical() { 0 } else { 1 };
                let (u, v): (f32, f32) =
                    (rng.random_range(-1.0..=1.0), rng.random_range(-1.0..=1.0));
                if pin.side != pout.side || layout.rect(ring[k]).size(travel) < 3.0 {
                    return None;
                }
                let c = safe.center();
                let mut p = c;
                p[travel] = c[travel] + 0.25 * u * safe.size(travel);
                p[1 - travel] = c[1 - travel] + 0.5 * wander * v * safe.size(1 - travel);
                Some(p)
            })
            .collect();
        let route = route_through(layout, &ring, &ps, &wander_points);
        let length = path_length(&route);
        let fits = length >= cfg.lap_length.min && length <= cfg.lap_length.max;
        last = Some((ps, route));
        if fits {
            break;
        }
    }
    let (ps, route) = last.expect("at least one attempt");
    (ring, ps, route)
}

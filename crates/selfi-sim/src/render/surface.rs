//! Procedural surface colours: wall and furniture patterns, pedestrians'
//! clothing, floor and ceiling textures, and distance shading.
//!
//! Patterns are evaluated per panorama column from the surface coordinate
//! `s` (m, [`crate::world::Collider::surface_coordinate`]) into a few
//! vertical bands, then per row from the height `z` (m) of the point seen.

use crate::scenario::{Appearance, PatternSpec};

/// Linear-ish RGB in `0..=255`, as `f32`.
pub(crate) type Rgb = [f32; 3];

/// A colour from sRGB bytes.
pub(crate) fn rgb(c: [u8; 3]) -> Rgb {
    [c[0] as f32, c[1] as f32, c[2] as f32]
}

/// `c * f`.
pub(crate) fn scale(c: Rgb, f: f32) -> Rgb {
    [c[0] * f, c[1] * f, c[2] * f]
}

/// `a * (1 - t) + b * t`.
pub(crate) fn mix(a: Rgb, b: Rgb, t: f32) -> Rgb {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

/// Surface shading: `colour * light * fog + fog_colour * (1 - fog)`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Shade {
    /// Multiplier on the surface colour (lighting times fog transmission).
    pub gain: f32,
    /// Additive fog term.
    pub fog: Rgb,
}

impl Shade {
    /// Shading for `light` (0..=1) and fog transmission `transmission` (0..=1).
    pub fn new(light: f32, transmission: f32, fog_color: Rgb) -> Self {
        Self {
            gain: light * transmission,
            fog: scale(fog_color, 1.0 - transmission),
        }
    }

    /// Apply to `c`.
    #[inline]
    pub fn apply(&self, c: Rgb) -> Rgb {
        [
            c[0] * self.gain + self.fog[0],
            c[1] * self.gain + self.fog[1],
            c[2] * self.gain + self.fog[2],
        ]
    }
}

/// Most bands a surface column carries.
const MAX_BANDS: usize = 6;

/// The colours of one vertical line of a surface: bands `[z_lo, z_hi)`
/// checked in order (first match wins), else `default`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SurfaceColumn {
    default: Rgb,
    bands: [(f32, f32, Rgb); MAX_BANDS],
    n: usize,
}

impl SurfaceColumn {
    fn uniform(default: Rgb) -> Self {
        Self {
            default,
            bands: [(0.0, 0.0, [0.0; 3]); MAX_BANDS],
            n: 0,
        }
    }

    fn band(mut self, lo: f32, hi: f32, c: Rgb) -> Self {
        if self.n < MAX_BANDS {
            self.bands[self.n] = (lo, hi, c);
            self.n += 1;
        }
        self
    }

    /// Colour at height `z` (m).
    #[inline]
    pub fn at(&self, z: f32) -> Rgb {
        for &(lo, hi, c) in &self.bands[..self.n] {
            if z >= lo && z < hi {
                return c;
            }
        }
        self.default
    }

    /// A wall column at surface coordinate `s` (m): skirting board plus the
    /// appearance's pattern.
    pub fn wall(app: &Appearance, s: f32) -> Self {
        let base = rgb(app.color);
        let accent = rgb(app.accent);
        let period = app.period.max(0.2);
        let skirting = scale(base, 0.5);
        match app.pattern {
            PatternSpec::Plain => Self::uniform(base).band(0.0, 0.1, skirting),
            PatternSpec::Stripes => {
                let u = fract(s / period);
                Self::uniform(if u < 0.3 { accent } else { base }).band(0.0, 0.1, skirting)
            }
            PatternSpec::Panels => {
                let k = floor_f(s / period);
                let u = s - k * period;
                if !(0.05..=period - 0.05).contains(&u) {
                    return Self::uniform(scale(base, 0.55));
                }
                let panel = scale(base, if parity(k) { 1.06 } else { 0.94 });
                Self::uniform(panel)
                    .band(0.0, 0.1, skirting)
                    .band(1.05, 1.12, scale(base, 0.6))
                    .band(0.1, 1.05, mix(panel, accent, 0.3))
            }
            PatternSpec::Posters => {
                let pitch = 2.0 * period;
                let k = floor_f(s / pitch);
                let u = s - k * pitch;
                let w = (0.55 * pitch).min(1.0);
                let x0 = 0.5 * (pitch - w);
                let column = Self::uniform(base).band(0.0, 0.1, skirting);
                if u < x0 || u > x0 + w {
                    return column;
                }
                let h = hash(k as i32, app.color);
                let a = poster_color(accent, h);
                let b = poster_color(accent, h.rotate_left(13));
                if u < x0 + 0.04 || u > x0 + w - 0.04 {
                    column.band(1.0, 1.8, [240.0, 240.0, 235.0])
                } else {
                    column
                        .band(1.0, 1.04, [240.0, 240.0, 235.0])
                        .band(1.76, 1.8, [240.0, 240.0, 235.0])
                        .band(1.04, 1.35, b)
                        .band(1.35, 1.76, a)
                }
            }
            PatternSpec::Doors => {
                let pitch = (2.5 * period).max(2.2);
                let k = floor_f(s / pitch);
                let u = s - k * pitch;
                let w = 0.9;
                let x0 = 0.5 * (pitch - w);
                let frame = scale(base, 0.35);
                let column = Self::uniform(base).band(0.0, 0.1, skirting);
                if u < x0 - 0.07 || u > x0 + w + 0.07 {
                    column
                } else if u < x0 || u > x0 + w {
                    column.band(0.0, 2.12, frame)
                } else {
                    column
                        .band(2.05, 2.12, frame)
                        .band(0.0, 2.05, mix(accent, [20.0; 3], 0.35))
                }
            }
        }
    }

    /// A furniture column of a piece `height` m high at surface coordinate
    /// `s`: kick plate, a top edge in the accent colour and the pattern.
    pub fn furniture(app: &Appearance, s: f32, height: f32) -> Self {
        let base = rgb(app.color);
        let accent = rgb(app.accent);
        let period = (0.5 * app.period).max(0.2);
        let body = match app.pattern {
            PatternSpec::Stripes if fract(s / period) < 0.3 => accent,
            PatternSpec::Panels => {
                let u = fract(s / period) * period;
                if !(0.03..=period - 0.03).contains(&u) {
                    scale(base, 0.5)
                } else {
                    base
                }
            }
            _ => base,
        };
        Self::uniform(body)
            .band(height - 0.05, f32::INFINITY, mix(accent, base, 0.3))
            .band(0.0, 0.06, scale(base, 0.4))
    }

    /// A small object: plain colour.
    pub fn small_object(app: &Appearance) -> Self {
        Self::uniform(rgb(app.color))
    }

    /// A pedestrian of `height` m with shirt colour `shirt`: shoes,
    /// trousers, shirt, face and hair. The head (above `0.84 h`) is
    /// narrower than the body; the caller draws it only where the column
    /// passes through it.
    pub fn pedestrian(shirt: [u8; 3], height: f32) -> Self {
        let h = hash(0x5eed, shirt);
        let trousers = TROUSERS[(h % TROUSERS.len() as u32) as usize];
        let skin = SKIN[((h >> 8) % SKIN.len() as u32) as usize];
        let hair = HAIR[((h >> 16) % HAIR.len() as u32) as usize];
        Self::uniform(rgb(shirt))
            .band(0.0, 0.05 * height, [30.0, 28.0, 26.0])
            .band(0.05 * height, 0.47 * height, trousers)
            .band(0.94 * height, f32::INFINITY, hair)
            .band(PEDESTRIAN_SHOULDER * height, 0.94 * height, skin)
    }
}

/// Height of the shoulders as a fraction of a pedestrian's height.
pub(crate) const PEDESTRIAN_SHOULDER: f32 = 0.84;

const TROUSERS: [Rgb; 5] = [
    [40.0, 45.0, 62.0],
    [26.0, 26.0, 30.0],
    [92.0, 92.0, 98.0],
    [172.0, 152.0, 120.0],
    [48.0, 64.0, 100.0],
];
const SKIN: [Rgb; 4] = [
    [228.0, 192.0, 162.0],
    [192.0, 146.0, 112.0],
    [142.0, 102.0, 72.0],
    [96.0, 66.0, 46.0],
];
const HAIR: [Rgb; 4] = [
    [30.0, 25.0, 20.0],
    [72.0, 50.0, 30.0],
    [150.0, 118.0, 74.0],
    [18.0, 18.0, 18.0],
];

fn parity(k: f32) -> bool {
    (k as i64).rem_euclid(2) == 0
}

/// `1.5 * 2^23`: adding it to an `f32` of magnitude below `2^22` rounds
/// it to an integer (ulp 1) in plain IEEE arithmetic, with no libm call
/// (`f32::floor` is one on the baseline x86-64 target).
const ROUNDING: f32 = 12_582_912.0;

/// `floor(x)` for `|x| < 2^22` (at exact integers it may return `x - 1`).
#[inline]
pub(crate) fn floor_f(x: f32) -> f32 {
    ((x - 0.5) + ROUNDING) - ROUNDING
}

/// Whether `floor(x)` is odd, for `|x| < 2^22` (as [`floor_f`]).
#[inline]
pub(crate) fn floor_is_odd(x: f32) -> bool {
    ((x - 0.5) + ROUNDING).to_bits() & 1 == 1
}

/// `x - floor(x)`, in `[0, 1]`.
#[inline]
pub(crate) fn fract(x: f32) -> f32 {
    x - floor_f(x)
}

/// A small integer hash (deterministic, platform independent).
pub(crate) fn hash(k: i32, c: [u8; 3]) -> u32 {
    let mut x = (k as u32)
        .wrapping_mul(0x9E37_79B9)
        .wrapping_add(u32::from_le_bytes([c[0], c[1], c[2], 0x5a]));
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^ (x >> 16)
}

/// A saturated poster colour near the accent, varying with `h`.
fn poster_color(accent: Rgb, h: u32) -> Rgb {
    let palette: [Rgb; 6] = [
        [210.0, 50.0, 45.0],
        [40.0, 120.0, 200.0],
        [245.0, 190.0, 40.0],
        [60.0, 160.0, 80.0],
        [150.0, 60.0, 160.0],
        [30.0, 30.0, 35.0],
    ];
    mix(palette[(h % 6) as usize], accent, 0.25)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn app(pattern: PatternSpec) -> Appearance {
        Appearance {
            color: [200, 180, 150],
            accent: [20, 60, 160],
            pattern,
            period: 1.0,
        }
    }

    #[test]
    fn plain_wall_has_skirting_and_base() {
        let c = SurfaceColumn::wall(&app(PatternSpec::Plain), 0.3);
        assert_eq!(c.at(1.0), [200.0, 180.0, 150.0]);
        assert_eq!(c.at(0.05), [100.0, 90.0, 75.0]);
    }

    #[test]
    fn stripes_alternate_along_the_wall() {
        let a = app(PatternSpec::Stripes);
        assert_eq!(SurfaceColumn::wall(&a, 0.1).at(1.0), [20.0, 60.0, 160.0]);
        assert_eq!(SurfaceColumn::wall(&a, 0.6).at(1.0), [200.0, 180.0, 150.0]);
    }

    #[test]
    fn posters_are_at_eye_height_and_differ() {
        let a = app(PatternSpec::Posters);
        let inside = SurfaceColumn::wall(&a, 1.0);
        assert_ne!(inside.at(1.5), [200.0, 180.0, 150.0]);
        assert_eq!(inside.at(0.5), [200.0, 180.0, 150.0]);
        assert_eq!(SurfaceColumn::wall(&a, 0.1).at(1.5), [200.0, 180.0, 150.0]);
    }

    #[test]
    fn doors_have_frames_and_leaves() {
        let a = app(PatternSpec::Doors);
        // pitch 2.5, door in [0.8, 1.7]
        let leaf = SurfaceColumn::wall(&a, 1.2).at(1.0);
        let frame = SurfaceColumn::wall(&a, 0.77).at(1.0);
        let wall = SurfaceColumn::wall(&a, 0.2).at(1.0);
        assert_ne!(leaf, wall);
        assert_eq!(frame, [70.0, 63.0, 52.5]);
        assert_eq!(wall, [200.0, 180.0, 150.0]);
    }

    #[test]
    fn fast_floor_matches_floor() {
        for i in -20_000..20_000 {
            let x = i as f32 * 0.0137 + 0.003;
            if x == x.floor() {
                // Documented: exact integers may round down by one.
                assert!(floor_f(x) == x || floor_f(x) == x - 1.0);
                continue;
            }
            assert_eq!(floor_f(x), x.floor(), "{x}");
            assert_eq!(
                floor_is_odd(x),
                (x.floor() as i64).rem_euclid(2) == 1,
                "{x}"
            );
            assert!((0.0..1.0).contains(&fract(x)));
        }
    }

    #[test]
    fn pedestrian_bands() {
        let c = SurfaceColumn::pedestrian([200, 20, 20], 1.7);
        assert_eq!(c.at(1.2), [200.0, 20.0, 20.0]);
        assert_ne!(c.at(0.4), [200.0, 20.0, 20.0]);
        assert_ne!(c.at(1.5), [200.0, 20.0, 20.0]);
        assert_ne!(c.at(1.65), c.at(1.5));
    }
}

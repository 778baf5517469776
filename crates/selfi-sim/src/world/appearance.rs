//! Seeded procedural appearance, so that views of a building are distinguishable.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::scenario::{Appearance, PatternSpec};

/// Draw a wall or furniture appearance from `rng`.
pub fn seeded_appearance(rng: &mut ChaCha8Rng, wall: bool) -> Appearance {
    let hue: f32 = rng.random_range(0.0..360.0);
    let (sat, val) = if wall {
        (rng.random_range(0.15..0.55), rng.random_range(0.55..0.9))
    } else {
        (rng.random_range(0.3..0.8), rng.random_range(0.35..0.8))
    };
    let color = hsv(hue, sat, val);
    let accent = hsv((hue + rng.random_range(90.0..270.0)) % 360.0, 0.7, 0.75);
    let patterns = if wall {
        &[
            PatternSpec::Stripes,
            PatternSpec::Panels,
            PatternSpec::Posters,
            PatternSpec::Doors,
            PatternSpec::Plain,
        ][..]
    } else {
        &[
            PatternSpec::Plain,
            PatternSpec::Panels,
            PatternSpec::Stripes,
        ][..]
    };
    Appearance {
        color,
        accent,
        pattern: patterns[rng.random_range(0..patterns.len())],
        period: rng.random_range(0.8..2.5),
    }
}

/// HSV (degrees, 0..1, 0..1) to sRGB bytes.
pub fn hsv(h: f32, s: f32, v: f32) -> [u8; 3] {
    let c = v * s;
    let hp = (h / 60.0) % 6.0;
    let x = c * (1.0 - ((hp % 2.0) - 1.0).abs());
    let (r, g, b) = match hp as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [
        ((r + m) * 255.0).round() as u8,
        ((g + m) * 255.0).round() as u8,
        ((b + m) * 255.0).round() as u8,
    ]
}

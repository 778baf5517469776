//! Bad scenario files a careful user tried (issue 14): values the schema
//! let through, sizes that aborted the process, and a parse error that
//! quoted a 100 MB line. Each must be refused, naming the field (or the
//! position), with a message of bounded length.

mod common;

use common::broken_scenario::{BASE, refuse};
use selfi_sim::parse_excerpt::EXCERPT_CHARS;
use selfi_sim::scenario::{MAX_LIST_ENTRIES, MAX_PEDESTRIANS, MAX_POINTS, Scenario};

/// `BASE` with an appearance of pattern period `period` on the wall.
fn wall_with_period(period: &str) -> String {
    BASE.replacen(
        "closed = true",
        &format!(
            "closed = true\nappearance = {{ color = [200, 200, 200], accent = [10, 10, 10], pattern = \"stripes\", period = {period} }}"
        ),
        1,
    )
}

#[test]
fn appearance_period_of_zero_is_refused_naming_the_field() {
    Scenario::from_toml_str(&wall_with_period("1.5"), "ok.toml").expect("a normal period");
    let msg = refuse(&wall_with_period("0.0"));
    assert!(msg.contains("walls[0].appearance.period"), "{msg}");
    assert!(msg.contains("got 0"), "{msg}");
}

#[test]
fn appearance_period_of_nan_or_infinity_is_refused_naming_the_field() {
    for bad in ["nan", "inf", "-1.0"] {
        let msg = refuse(&wall_with_period(bad));
        assert!(msg.contains("walls[0].appearance.period"), "{bad}: {msg}");
    }
    let text = BASE.replace(
        "size = [1.0, 1.0] }",
        "size = [1.0, 1.0] }\nappearance = { color = [1, 2, 3], accent = [4, 5, 6], pattern = \"panels\", period = nan }",
    );
    let msg = refuse(&text);
    assert!(msg.contains("furniture[0].appearance.period"), "{msg}");
}

#[test]
fn pedestrian_route_with_a_repeated_point_is_refused_naming_pedestrian_and_point() {
    let text = BASE.replace(
        "route = [[1.0, 1.0], [9.0, 1.0]]",
        "route = [[1.0, 1.0], [5.0, 1.0], [5.0, 1.0], [9.0, 1.0]]",
    );
    let msg = refuse(&text);
    assert!(msg.contains("pedestrians[0].route[2]"), "{msg}");
    assert!(msg.contains("pedestrian 0"), "{msg}");
    assert!(msg.contains("(5, 1)"), "{msg}");
}

#[test]
fn a_billion_pedestrians_in_a_stream_are_refused_naming_the_bound() {
    let text = BASE.replace(
        "speed = 1.2",
        "speed = 1.2\nrepeat = { count = 1000000000, interval = 1.0 }",
    );
    let msg = refuse(&text);
    assert!(msg.contains("pedestrians[0].repeat.count"), "{msg}");
    assert!(msg.contains(&MAX_PEDESTRIANS.to_string()), "{msg}");
}

#[test]
fn pedestrians_over_the_bound_in_all_streams_are_refused() {
    let stream = "\n[[pedestrians]]\nroute = [[1.0, 1.0], [9.0, 1.0]]\nrepeat = { count = 6000, interval = 1.0 }\n";
    let text = format!("{BASE}{stream}{stream}");
    let msg = refuse(&text);
    assert!(msg.contains("pedestrians[2]"), "{msg}");
    assert!(msg.contains("12001"), "{msg}");
    // At the bound it loads.
    let ok = format!(
        "{BASE}\n[[pedestrians]]\nroute = [[1.0, 1.0], [9.0, 1.0]]\nrepeat = {{ count = {}, interval = 1.0 }}\n",
        MAX_PEDESTRIANS - 1
    );
    Scenario::from_toml_str(&ok, "ok.toml").expect("at the bound");
}

#[test]
fn too_many_objects_are_refused_naming_the_list_and_the_bound() {
    let object =
        "\n[[small_objects]]\nshape = { type = \"circle\", center = [2.0, 5.0], radius = 0.2 }\n";
    let text = format!("{BASE}{}", object.repeat(MAX_LIST_ENTRIES));
    let msg = refuse(&text);
    assert!(msg.contains("`small_objects`"), "{msg}");
    assert!(msg.contains(&MAX_LIST_ENTRIES.to_string()), "{msg}");
}

#[test]
fn a_polyline_with_too_many_points_is_refused_naming_it() {
    let points: Vec<String> = (0..=MAX_POINTS)
        .map(|i| format!("[{}, 0.5]", 1.0 + 8.0 * i as f32 / MAX_POINTS as f32))
        .collect();
    let text = BASE.replace(
        "route = [[1.0, 1.0], [9.0, 1.0]]",
        &format!("route = [{}]", points.join(", ")),
    );
    let msg = refuse(&text);
    assert!(msg.contains("pedestrians[0].route"), "{msg}");
    assert!(msg.contains(&MAX_POINTS.to_string()), "{msg}");
}

#[test]
fn an_unterminated_string_on_a_huge_line_quotes_a_short_excerpt_once() {
    let huge = "x".repeat(5_000_000);
    let text = BASE.replace(
        "name = \"test\"",
        &format!("name = \"test\"\ndescription = \"{huge}"),
    );
    let msg = refuse(&text);
    assert!(
        msg.len() < 4 * EXCERPT_CHARS + 600,
        "the message has {} bytes",
        msg.len()
    );
    assert!(msg.contains("line 3"), "names the line: {msg}");
    assert!(msg.contains('…'), "marks the cut: {msg}");

    let json = format!("{{\"name\": \"{huge}");
    let err = Scenario::from_json_str(&json, "broken.json").unwrap_err();
    assert!(err.to_string().len() < 4 * EXCERPT_CHARS + 600);
}

#[test]
fn a_huge_unknown_key_is_not_quoted_whole() {
    let key = "k".repeat(1_000_000);
    let text = BASE.replace("name = \"test\"", &format!("name = \"test\"\n{key} = 1"));
    let msg = refuse(&text);
    assert!(msg.len() < 4 * EXCERPT_CHARS + 600, "{} bytes", msg.len());
    assert!(msg.contains("unknown field"), "{msg}");
}

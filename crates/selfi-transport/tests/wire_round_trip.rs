//! Every message kind through the wire and back, bit for bit; and each way
//! a buffer is refused, with the error that names it.

mod common;

use common::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use safetensors::Dtype;
use selfi_learn::runtime::{LearnerMessage, Rejection, RobotMessage, RobotStatus};
use selfi_transport::layout::{self, Dim};
use selfi_transport::{
    Envelope, MessageKind, WIRE_FORMAT_VERSION, WireError, WireLimits, decode_robot_message,
    encode_learner_message, encode_robot_message, keys,
};

fn rng() -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(2024)
}

fn robot_envelope(sequence: u64, policy_version: u64) -> Envelope {
    Envelope::new(fleet(), sequence, policy_version)
}

fn encode_transition(t: selfi_learn::online::Transition) -> Vec<u8> {
    encode_robot_message(&robot_envelope(5, 9), &transition_message(t)).unwrap()
}

fn receive_transition(bytes: &[u8], robot_id: u32) -> Result<RobotMessage, WireError> {
    learner_receiver()
        .robot_message(&keys::transitions(&fleet(), robot_id), bytes)
        .map(|d| d.message)
}

#[test]
fn transitions_round_trip_bit_exact() {
    let mut rng = rng();
    let mut cases = vec![
        transition(&mut rng, 0, 0, 0),
        transition(&mut rng, 3, 5, 2),
        transition(&mut rng, u32::MAX, 4096, 256),
    ];
    // Values whose bits a careless codec would change: -0, subnormals, extremes.
    let mut edge = transition(&mut rng, 7, 3, 1);
    edge.features[0] = -0.0;
    edge.features[1] = f32::from_bits(1);
    edge.features[2] = f32::MAX;
    edge.features[3] = f32::MIN;
    edge.next_features[0] = f32::MIN_POSITIVE;
    edge.objective.point_cloud[0] = [-0.0, f32::from_bits(0x807f_ffff)];
    edge.plan[0] = [0.0, -0.0];
    edge.reward = -0.0;
    cases.push(edge);
    for t in cases {
        let robot_id = t.robot_id;
        let bytes = encode_transition(t.clone());
        let decoded = learner_receiver()
            .robot_message(&keys::transitions(&fleet(), robot_id), &bytes)
            .unwrap();
        assert_eq!(decoded.header.kind, MessageKind::Transition);
        assert_eq!(decoded.header.fleet, fleet());
        assert_eq!(decoded.header.robot_id, Some(robot_id));
        assert_eq!(decoded.header.sequence, 5);
        assert_eq!(decoded.header.policy_version, 9);
        let RobotMessage::Transition(got) = decoded.message else {
            panic!("not a transition");
        };
        assert_eq!(got.transition, t);
        assert_eq!(float_bits(&got.transition), float_bits(&t));
    }
}

#[test]
fn robot_status_round_trips() {
    let mut rng = rng();
    for finished in [false, true] {
        let status = RobotStatus {
            finished,
            ..robot_status(&mut rng, 4)
        };
        let envelope = robot_envelope(u64::MAX, status.actor_version);
        let bytes = encode_robot_message(&envelope, &RobotMessage::Status(status.clone())).unwrap();
        let decoded = learner_receiver()
            .robot_message(&keys::robot_status(&fleet(), 4), &bytes)
            .unwrap();
        assert_eq!(decoded.header.sequence, u64::MAX);
        assert_eq!(decoded.message, RobotMessage::Status(status.clone()));
        let RobotMessage::Status(got) = decoded.message else {
            unreachable!()
        };
        assert_eq!(got.robot_time.to_bits(), status.robot_time.to_bits());
    }
}

#[test]
fn weights_round_trip_byte_for_byte() {
    let mut rng = rng();
    for len in [0, 1, 1000, 300_000] {
        let w = weights(&mut rng, len);
        let envelope = Envelope::new(fleet(), 2, w.weights.version);
        let bytes = encode_learner_message(&envelope, &LearnerMessage::Weights(w.clone())).unwrap();
        let decoded = robot_receiver()
            .learner_message(&keys::actor(&fleet()), &bytes, None)
            .unwrap();
        assert_eq!(decoded.header.robot_id, None);
        assert_eq!(decoded.header.policy_version, w.weights.version);
        assert_eq!(learner_weights(&decoded.message), Some(&w));
    }
}

#[test]
fn learner_status_round_trips() {
    let mut rng = rng();
    let s = learner_status(&mut rng);
    let envelope = Envelope::new(fleet(), 0, s.latest_version);
    let bytes = encode_learner_message(&envelope, &LearnerMessage::Status(s)).unwrap();
    let decoded = robot_receiver()
        .learner_message(&keys::learner_status(&fleet()), &bytes, Some(u64::MAX))
        .unwrap();
    assert_eq!(decoded.message, LearnerMessage::Status(s));
}

#[test]
fn the_buffer_is_plain_safetensors_with_the_documented_layout() {
    let mut rng = rng();
    let bytes = encode_transition(transition(&mut rng, 3, 5, 2));
    let raw = Raw::split(&bytes);
    let mut keys: Vec<&str> = raw.metadata.keys().map(String::as_str).collect();
    keys.sort();
    assert_eq!(
        keys,
        [
            "checksum",
            "fleet",
            "format",
            "format_version",
            "kind",
            "policy_version",
            "robot_id",
            "schema_version",
            "sequence"
        ]
    );
    assert_eq!(raw.metadata["format"], "selfi-message");
    assert_eq!(
        raw.metadata["format_version"],
        WIRE_FORMAT_VERSION.to_string()
    );
    assert_eq!(raw.metadata["kind"], "transition");
    assert_eq!(raw.metadata["robot_id"], "3");
    assert_eq!(raw.tensors.len(), layout::TRANSITION.len());
    for spec in layout::TRANSITION {
        let (_, dtype, shape, _) = raw.tensors.iter().find(|t| t.0 == spec.name).unwrap();
        assert_eq!(*dtype, spec.dtype, "{}", spec.name);
        assert_eq!(shape.len(), spec.shape.len(), "{}", spec.name);
        for (n, d) in shape.iter().zip(spec.shape) {
            if let Dim::Fixed(m) = d {
                assert_eq!(n, m, "{}", spec.name);
            }
        }
    }
    let (_, _, cloud_shape, _) = raw.tensors.iter().find(|t| t.0 == "cloud").unwrap();
    assert_eq!(cloud_shape, &[5, 2]);
}

#[test]
fn one_message_always_encodes_to_the_same_bytes() {
    let mut rng = rng();
    let t = transition(&mut rng, 3, 5, 2);
    let first = encode_transition(t.clone());
    for _ in 0..20 {
        assert_eq!(encode_transition(t.clone()), first);
    }
    let text = std::str::from_utf8(&first[8..40]).unwrap();
    assert!(
        text.starts_with(r#"{"__metadata__":{"checksum":""#),
        "{text}"
    );
}

#[test]
fn the_format_doc_lists_every_tensor_and_metadata_key() {
    let doc = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/formats/messages.md"
    ))
    .unwrap();
    for kind in MessageKind::ALL {
        assert!(doc.contains(&format!("`{}`", kind.name())), "{kind}");
        for spec in layout::layout(kind) {
            let row = format!(
                "| `{}` | {} | `{}` |",
                spec.name, spec.dtype, spec.shape_doc
            );
            assert!(doc.contains(&row), "docs lack the row {row}");
        }
    }
    for key in selfi_transport::wire::meta_keys::ALL {
        assert!(doc.contains(&format!("`{key}`")), "{key}");
    }
}

// ---- refusals, each named after what it pins ----

#[test]
fn a_flipped_data_byte_fails_the_checksum() {
    let mut rng = rng();
    let mut bytes = encode_transition(transition(&mut rng, 3, 5, 2));
    let last = bytes.len() - 1;
    bytes[last] ^= 0x01;
    assert!(matches!(
        receive_transition(&bytes, 3),
        Err(WireError::ChecksumMismatch { .. })
    ));
}

#[test]
fn an_edited_sequence_number_fails_the_checksum() {
    let mut rng = rng();
    let bytes = encode_transition(transition(&mut rng, 3, 5, 2));
    let mut raw = Raw::split(&bytes);
    raw.metadata.insert("sequence".into(), "6".into());
    let forged = raw.join_as_is(raw.metadata.clone());
    assert!(matches!(
        receive_transition(&forged, 3),
        Err(WireError::ChecksumMismatch { .. })
    ));
}

#[test]
fn a_message_over_the_size_limit_is_refused_by_its_length() {
    let mut rng = rng();
    let bytes = encode_transition(transition(&mut rng, 3, 5, 2));
    let tight = WireLimits {
        max_message_bytes: bytes.len() - 1,
        ..WireLimits::default()
    };
    assert_eq!(
        decode_robot_message(&bytes, &tight).unwrap_err(),
        WireError::TooLarge {
            bytes: bytes.len(),
            max: bytes.len() - 1
        }
    );
    // The learner's own bound admits the largest valid transition and no more.
    let largest = encode_transition(transition(&mut rng, 3, 4096, 256));
    let bound = WireLimits::for_robot_messages(&limits());
    assert!(largest.len() <= bound.max_message_bytes);
    let mut too_big = transition(&mut rng, 3, 4096, 256);
    too_big.objective.point_cloud.extend(vec![[0.0; 2]; 5000]);
    let too_big = encode_transition(too_big);
    assert!(matches!(
        receive_transition(&too_big, 3),
        Err(WireError::TooLarge { .. })
    ));
}

#[test]
fn a_huge_declared_header_length_is_refused_before_parsing() {
    let mut rng = rng();
    let mut bytes = encode_transition(transition(&mut rng, 3, 5, 2));
    bytes[..8].copy_from_slice(&u64::MAX.to_le_bytes());
    assert!(matches!(
        receive_transition(&bytes, 3),
        Err(WireError::HeaderTooLarge {
            declared: u64::MAX,
            ..
        })
    ));
}

#[test]
fn a_truncated_message_is_refused() {
    let mut rng = rng();
    let bytes = encode_transition(transition(&mut rng, 3, 5, 2));
    for len in [0, 7, 8, 100, bytes.len() - 1] {
        assert!(receive_transition(&bytes[..len], 3).is_err(), "{len}");
    }
}

/// safetensors 0.8 adds the end of the last tensor's data to the header
/// length unchecked: offsets summing to nearly 2^64 made the decoder panic
/// in debug builds (and wrap in release ones).
#[test]
fn data_offsets_summing_to_nearly_u64_max_are_refused_without_a_panic() {
    let size = (1u64 << 61) - 1; // the largest U8 tensor safetensors sizes
    let tensors: Vec<String> = (0..8)
        .map(|i| {
            let (start, end) = (size * i, size * (i + 1));
            format!(r#""t{i}":{{"dtype":"U8","shape":[{size}],"data_offsets":[{start},{end}]}}"#)
        })
        .collect();
    let header = format!("{{{}}}", tensors.join(","));
    let mut bytes = (header.len() as u64).to_le_bytes().to_vec();
    bytes.extend(header.as_bytes());
    let err = decode_robot_message(&bytes, &WireLimits::default()).unwrap_err();
    assert!(matches!(err, WireError::Safetensors { .. }), "{err}");
    assert!(
        err.to_string().contains("data offset or dimension"),
        "{err}"
    );
}

fn edited(edit: impl FnOnce(&mut Raw)) -> Vec<u8> {
    let mut rng = rng();
    let bytes = encode_transition(transition(&mut rng, 3, 5, 2));
    let mut raw = Raw::split(&bytes);
    edit(&mut raw);
    raw.join()
}

#[test]
fn another_wire_format_version_is_refused() {
    let bytes = edited(|r| {
        r.metadata.insert("format_version".into(), "2".into());
    });
    assert_eq!(
        receive_transition(&bytes, 3).unwrap_err(),
        WireError::FormatVersion {
            found: 2,
            supported: 1
        }
    );
}

#[test]
fn another_schema_version_is_refused() {
    let bytes = edited(|r| {
        r.metadata.insert("schema_version".into(), "7".into());
    });
    assert!(matches!(
        receive_transition(&bytes, 3),
        Err(WireError::SchemaVersion { found: 7, .. })
    ));
}

#[test]
fn a_non_canonical_integer_is_refused() {
    for value in ["05", "+5", " 5", "5 ", "", "-1", "18446744073709551616"] {
        let bytes = edited(|r| {
            r.metadata.insert("sequence".into(), value.into());
        });
        assert!(
            matches!(
                receive_transition(&bytes, 3),
                Err(WireError::BadMetadata {
                    key: "sequence",
                    ..
                })
            ),
            "{value:?}"
        );
    }
}

#[test]
fn an_unknown_kind_or_metadata_key_is_refused() {
    let bytes = edited(|r| {
        r.metadata.insert("kind".into(), "telemetry".into());
    });
    assert!(matches!(
        receive_transition(&bytes, 3),
        Err(WireError::UnknownKind { .. })
    ));
    let bytes = edited(|r| {
        r.metadata.insert("priority".into(), "high".into());
    });
    assert!(matches!(
        receive_transition(&bytes, 3),
        Err(WireError::UnexpectedMetadata { .. })
    ));
    let bytes = edited(|r| {
        r.metadata.remove("fleet");
    });
    assert_eq!(
        receive_transition(&bytes, 3).unwrap_err(),
        WireError::MissingMetadata { key: "fleet" }
    );
}

#[test]
fn a_learner_message_sent_to_the_learner_is_refused() {
    let mut rng = rng();
    let s = learner_status(&mut rng);
    let bytes = encode_learner_message(
        &Envelope::new(fleet(), 0, s.latest_version),
        &LearnerMessage::Status(s),
    )
    .unwrap();
    assert!(matches!(
        decode_robot_message(&bytes, &WireLimits::default()),
        Err(WireError::WrongDirection {
            kind: "learner_status",
            ..
        })
    ));
}

#[test]
fn nan_in_features_is_refused_naming_the_tensor() {
    let mut rng = rng();
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let mut t = transition(&mut rng, 3, 5, 2);
        t.next_features[4] = bad;
        let err = receive_transition(&encode_transition(t), 3).unwrap_err();
        assert_eq!(
            err,
            WireError::NonFinite {
                tensor: "next_features"
            }
        );
        assert!(err.to_string().contains("next_features"), "{err}");
    }
}

#[test]
fn a_plan_of_the_wrong_shape_is_refused() {
    let bytes = edited(|r| r.tensor_mut("plan").2 = vec![16]);
    assert_eq!(
        receive_transition(&bytes, 3).unwrap_err(),
        WireError::WrongShape {
            tensor: "plan",
            found: vec![16],
            expected: "[8, 2]"
        }
    );
    let bytes = edited(|r| r.tensor_mut("cloud").2 = vec![10, 1]);
    assert!(matches!(
        receive_transition(&bytes, 3),
        Err(WireError::WrongShape {
            tensor: "cloud",
            ..
        })
    ));
}

#[test]
fn a_tensor_of_the_wrong_dtype_is_refused() {
    let bytes = edited(|r| r.tensor_mut("features").1 = Dtype::I32);
    assert_eq!(
        receive_transition(&bytes, 3).unwrap_err(),
        WireError::WrongDtype {
            tensor: "features",
            found: "I32".into(),
            expected: "F32"
        }
    );
}

#[test]
fn a_flag_other_than_zero_or_one_is_refused() {
    let bytes = edited(|r| r.tensor_mut("flags").3[2] = 2);
    assert_eq!(
        receive_transition(&bytes, 3).unwrap_err(),
        WireError::BadFlag {
            tensor: "flags",
            index: 2,
            value: 2
        }
    );
}

#[test]
fn a_missing_or_extra_tensor_is_refused() {
    let bytes = edited(|r| r.tensors.retain(|t| t.0 != "reward"));
    assert!(matches!(
        receive_transition(&bytes, 3),
        Err(WireError::MissingTensor {
            tensor: "reward",
            ..
        })
    ));
    let bytes = edited(|r| {
        r.tensors
            .push(("extra".into(), Dtype::U8, vec![1], vec![0]))
    });
    assert!(matches!(
        receive_transition(&bytes, 3),
        Err(WireError::UnexpectedTensor { .. })
    ));
}

#[test]
fn a_robot_publishing_under_another_robots_key_is_refused() {
    let mut rng = rng();
    let bytes = encode_transition(transition(&mut rng, 3, 5, 2));
    let err = receive_transition(&bytes, 4).unwrap_err();
    assert!(matches!(err, WireError::WrongKey { .. }), "{err}");
    assert!(err.to_string().contains("robot 3"), "{err}");
    // A transition on the status key.
    assert!(matches!(
        learner_receiver().robot_message(&keys::robot_status(&fleet(), 3), &bytes),
        Err(WireError::WrongKey { .. })
    ));
    // The metadata id edited to match the other key (checksum redone) passes
    // as robot 4's: the wire format detects damage, not forgery; who may
    // publish under which key is Zenoh access control's job (issue 12, item 6).
    let forged = edited(|r| {
        r.metadata.insert("robot_id".into(), "4".into());
    });
    let decoded = receive_transition(&forged, 4).unwrap();
    let RobotMessage::Transition(t) = decoded else {
        unreachable!()
    };
    assert_eq!(t.transition.robot_id, 4, "the id comes from the envelope");
}

#[test]
fn a_message_of_another_fleet_is_refused() {
    let bytes = edited(|r| {
        r.metadata.insert("fleet".into(), "lab-2".into());
    });
    assert!(matches!(
        receive_transition(&bytes, 3),
        Err(WireError::WrongFleet { .. })
    ));
    let bytes = edited(|r| {
        r.metadata.insert("fleet".into(), "Lab/2".into());
    });
    assert!(matches!(
        receive_transition(&bytes, 3),
        Err(WireError::BadMetadata { key: "fleet", .. })
    ));
    let mut rng = rng();
    let bytes = encode_transition(transition(&mut rng, 3, 5, 2));
    let other = keys::transitions(&selfi_transport::FleetName::new("lab-2").unwrap(), 3);
    assert!(matches!(
        learner_receiver().robot_message(&other, &bytes),
        Err(WireError::WrongFleet { .. })
    ));
}

#[test]
fn weights_naming_a_robot_are_refused() {
    let mut rng = rng();
    let w = weights(&mut rng, 10);
    let bytes = encode_learner_message(
        &Envelope::new(fleet(), 0, w.weights.version),
        &LearnerMessage::Weights(w),
    )
    .unwrap();
    let mut raw = Raw::split(&bytes);
    raw.metadata.insert("robot_id".into(), "1".into());
    assert!(matches!(
        robot_receiver().learner_message(&keys::actor(&fleet()), &raw.join(), None),
        Err(WireError::UnexpectedMetadata { .. })
    ));
}

#[test]
fn stale_weights_are_refused_by_validation() {
    let mut rng = rng();
    let w = weights(&mut rng, 10);
    let version = w.weights.version;
    let bytes = encode_learner_message(
        &Envelope::new(fleet(), 0, version),
        &LearnerMessage::Weights(w),
    )
    .unwrap();
    assert_eq!(
        robot_receiver()
            .learner_message(&keys::actor(&fleet()), &bytes, Some(version))
            .unwrap_err(),
        WireError::Rejected(Rejection::StaleWeights {
            version,
            newest: version
        })
    );
}

#[test]
fn validation_runs_after_decoding() {
    let mut rng = rng();
    let mut t = transition(&mut rng, 3, 5, 2);
    t.plan[3] = [5.0, 0.0];
    assert!(matches!(
        receive_transition(&encode_transition(t), 3),
        Err(WireError::Rejected(Rejection::OutOfBounds {
            field: "plan",
            ..
        }))
    ));
    let mut t = transition(&mut rng, 3, 5, 2);
    t.features.push(0.0);
    assert!(matches!(
        receive_transition(&encode_transition(t), 3),
        Err(WireError::Rejected(Rejection::Length {
            field: "features",
            ..
        }))
    ));
}

#[test]
fn the_encoder_refuses_inconsistent_versions() {
    let mut rng = rng();
    let s = robot_status(&mut rng, 1);
    let envelope = robot_envelope(0, s.actor_version.wrapping_add(1));
    assert!(matches!(
        encode_robot_message(&envelope, &RobotMessage::Status(s.clone())),
        Err(WireError::InconsistentVersion { .. })
    ));
    let old = RobotStatus {
        schema_version: 0,
        ..s.clone()
    };
    assert!(matches!(
        encode_robot_message(
            &robot_envelope(0, old.actor_version),
            &RobotMessage::Status(old)
        ),
        Err(WireError::SchemaVersion { found: 0, .. })
    ));
}

#[test]
fn long_untrusted_strings_are_capped_in_errors() {
    let bytes = edited(|r| {
        r.metadata.insert("kind".into(), "k".repeat(5000));
    });
    let message = receive_transition(&bytes, 3).unwrap_err().to_string();
    assert!(message.len() < 300, "{message}");
}

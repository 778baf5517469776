//! The learner's `transition_ack` on the wire: it round-trips, it is taken
//! only on its own robot's ack key, and 200,000 seeded mutations of it
//! (bit flips, byte changes, truncations, insertions) through
//! `WireReceiver::transition_ack` never panic; every buffer accepted is a
//! real acknowledgement that re-encodes to the same content.

mod common;

use common::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use selfi_transport::{
    Envelope, MessageKind, TransitionAck, WireError, decode_learner_message, decode_transition_ack,
    encode_transition_ack, keys,
};

fn ack() -> TransitionAck {
    TransitionAck {
        next_transition: 41,
        durable_transition: 30,
        next_status: 7,
        incarnation: 0xdead_beef_0042,
        resend: true,
    }
}

fn encoded(robot_id: u32) -> Vec<u8> {
    encode_transition_ack(&Envelope::new(fleet(), 3, 12), robot_id, &ack()).unwrap()
}

#[test]
fn an_ack_round_trips_and_is_taken_only_on_its_robots_key() {
    let rx = robot_receiver();
    let bytes = encoded(5);
    let d = rx.transition_ack(&keys::ack(&fleet(), 5), &bytes).unwrap();
    assert_eq!(d.message, ack());
    assert_eq!(d.header.kind, MessageKind::TransitionAck);
    assert_eq!(
        (
            d.header.robot_id,
            d.header.sequence,
            d.header.policy_version
        ),
        (Some(5), 3, 12)
    );
    // Another robot's ack key, the learner's status key, or the decoder of
    // the runtime's learner messages: refused, naming why.
    for key in [keys::ack(&fleet(), 6), keys::learner_status(&fleet())] {
        assert!(
            matches!(
                rx.transition_ack(&key, &bytes),
                Err(WireError::WrongKey { .. })
            ),
            "{key}"
        );
    }
    let limits = rx.wire_limits();
    assert!(matches!(
        decode_learner_message(&bytes, limits),
        Err(WireError::WrongDirection { .. })
    ));
    assert!(matches!(
        rx.learner_message(&keys::learner_status(&fleet()), &bytes, None),
        Err(WireError::WrongDirection { .. })
    ));
}

#[test]
fn mutated_acks_never_panic_and_accepted_ones_are_real() {
    let rx = robot_receiver();
    let key = keys::ack(&fleet(), 5);
    let base = encoded(5);
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let mut accepted = 0;
    for _ in 0..200_000 {
        let mut b = base.clone();
        for _ in 0..rng.random_range(1..=3) {
            match rng.random_range(0..4) {
                0 => {
                    let i = rng.random_range(0..b.len());
                    b[i] ^= 1 << rng.random_range(0..8);
                }
                1 => {
                    let i = rng.random_range(0..b.len());
                    b[i] = rng.random();
                }
                2 => b.truncate(rng.random_range(0..b.len())),
                _ => {
                    let i = rng.random_range(0..=b.len());
                    b.insert(i, rng.random());
                }
            }
            if b.is_empty() {
                break;
            }
        }
        if let Ok(d) = rx.transition_ack(&key, &b) {
            accepted += 1;
            let h = &d.header;
            let again = encode_transition_ack(
                &Envelope::new(h.fleet.clone(), h.sequence, h.policy_version),
                5,
                &d.message,
            )
            .unwrap();
            assert_eq!(decode_transition_ack(&again, rx.wire_limits()).unwrap(), d);
        }
    }
    // The checksum covers every byte: a mutation that is accepted is one
    // that left the content as it was (e.g. a change in JSON spacing).
    assert!(accepted < 2_000, "{accepted} mutated acks accepted");
}

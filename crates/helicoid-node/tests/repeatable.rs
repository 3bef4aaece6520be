//! With `allocator.iteration_budget` the node's answers depend only on the sequence of
//! input states, not on how the loop met them: two controllers replay the soak
//! programme (`common/soak_programme.rs`), one getting each sample once on its own
//! tick, the other getting some samples twice (the same state re-sent with a new
//! sequence number, as a lockstep simulator does when an answer is late) and ticking
//! without a sample in between (a sample answered on a later tick, repeated answers).
//! Every answer to a state must be bit-identical in both.

#[path = "common/soak_programme.rs"]
mod programme;

use helicoid_ipc::ContactState;
use helicoid_node::config::{NodeConfig, DEFAULT_CONFIG};
use helicoid_node::controller::Controller;
use helicoid_node::result::{Status, TickResult};

const MS: u64 = 1_000_000;

fn controller(budget: u32, exact: bool) -> Controller {
    let mut cfg = NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap();
    cfg.allocator.iteration_budget = budget;
    cfg.allocator.exact.enabled = exact;
    Controller::new(&cfg).unwrap()
}

fn bits(r: &TickResult) -> Vec<u64> {
    r.forces.iter().flat_map(|v| v.iter().map(|x| x.to_bits())).collect()
}

#[test]
fn answers_follow_the_states_not_the_ticks() {
    for (budget, exact) in [(3, true), (3, false), (40, false)] {
        let (mut once, mut twice) = (controller(budget, exact), controller(budget, exact));
        let (mut a, mut b) = (TickResult::default(), TickResult::default());
        let mut sample = ContactState::default();
        let (mut seq_b, mut now_b) = (0u64, 10 * MS);
        let mut counts = [0u64; Status::COUNT];
        // The whole programme (25.3 s): gaits, slopes, ice, shoves beyond the cones.
        for k in 0..25_300u64 {
            programme::generate(k as f64 * 1e-3, 20.0, &mut sample);
            let now_a = 10 * MS + k * MS;
            sample.sequence = k + 1;
            sample.stamp_ns = now_a;
            once.step(Some(&sample), now_a, 0, &mut a);
            counts[a.status.code() as usize] += 1;
            // The other: the same state, sometimes sent twice, sometimes a tick without
            // a sample after it; its clock runs ahead on those extra ticks.
            let sends = 1 + (k % 3 == 1) as u64;
            for _ in 0..sends {
                seq_b += 1;
                sample.sequence = seq_b;
                sample.stamp_ns = now_b;
                twice.step(Some(&sample), now_b, 0, &mut b);
                now_b += MS / 4;
                assert_eq!(b.input_sequence, seq_b);
                assert_eq!(
                    (b.status, bits(&b)),
                    (a.status, bits(&a)),
                    "budget {budget}, exact {exact}, tick {k}"
                );
            }
            if k % 5 == 0 {
                twice.step(None, now_b, 0, &mut b);
                now_b += MS / 4;
                assert_eq!(bits(&b), bits(&a), "a tick without a sample repeats the answer");
            }
        }
        let solver = counts[Status::Solved.code() as usize] + counts[Status::Timeout.code() as usize];
        assert!(solver > 500, "budget {budget}: {counts:?}");
        if budget == 3 {
            assert!(
                counts[Status::Timeout.code() as usize] > 50,
                "budget {budget}: {counts:?}"
            );
        }
    }
}

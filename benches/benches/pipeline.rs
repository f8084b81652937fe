//! The pipeline's plumbing: the crossbeam channel between threads (send → receive latency,
//! measured as half a ping-pong round trip between two threads, against the same channel
//! used within one thread), and the robot-link codec.
//! Run: `cargo bench -p craneswing-benches --bench pipeline`.

use craneswing_bridge::protocol::{Packet, Reference};
use criterion::{black_box, criterion_group, criterion_main, Criterion};

#[derive(Clone, Copy)]
struct Sample {
    _t: i64,
    _theta: [f64; 2],
}

fn channel(c: &mut Criterion) {
    let mut g = c.benchmark_group("channel");
    let (tx, rx) = crossbeam_channel::bounded::<Sample>(4);
    let s = Sample { _t: 1, _theta: [0.01, 0.02] };
    g.bench_function("same_thread_send_recv", |b| {
        b.iter(|| {
            tx.send(black_box(s)).unwrap();
            rx.recv().unwrap()
        })
    });
    // Ping-pong with a named echo thread: one iteration = two one-way trips.
    let (ping_tx, ping_rx) = crossbeam_channel::bounded::<Sample>(1);
    let (pong_tx, pong_rx) = crossbeam_channel::bounded::<Sample>(1);
    let echo = std::thread::Builder::new()
        .name("echo".into())
        .spawn(move || {
            for m in ping_rx.iter() {
                if pong_tx.send(m).is_err() {
                    break;
                }
            }
        })
        .unwrap();
    g.bench_function("cross_thread_round_trip", |b| {
        b.iter(|| {
            ping_tx.send(black_box(s)).unwrap();
            pong_rx.recv().unwrap()
        })
    });
    drop(ping_tx);
    let _ = echo.join();
    g.finish();
}

fn codec(c: &mut Criterion) {
    let p = Packet::Reference(Reference { session: 1, seq: 2, t_ns: 3, x: 0.1, y: 0.2, flags: 0 });
    let bytes = p.encode();
    c.bench_function("protocol/encode_reference", |b| b.iter(|| black_box(&p).encode()));
    c.bench_function("protocol/decode_reference", |b| b.iter(|| Packet::decode(black_box(&bytes))));
}

criterion_group!(benches, channel, codec);
criterion_main!(benches);

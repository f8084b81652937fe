//! Any bytes into the robot-link decoder: it must return, never panic, and anything it
//! accepts must re-encode to the same bytes.
#![no_main]
use craneswing_bridge::protocol::Packet;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(p) = Packet::decode(data) {
        assert_eq!(p.encode(), data);
    }
});

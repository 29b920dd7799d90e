//! The framing's COBS against an independent implementation (the `cobs` crate): the same encoding
//! for every input the link can carry, and each decodes the other's output.
use linarm_proto::framing::{cobs_decode, cobs_encode, MAX_BODY};
use proptest::prelude::*;

proptest! {
    #[test]
    fn same_bytes_as_the_cobs_crate(raw in proptest::collection::vec(prop_oneof![Just(0u8), any::<u8>()], 0..=MAX_BODY + 2)) {
        let mut ours = [0u8; 64];
        let n = cobs_encode(&raw, &mut ours).expect("a frame fits");
        let mut theirs = [0u8; 64];
        let m = cobs::try_encode(&raw, &mut theirs).expect("a frame fits");
        prop_assert_eq!(&ours[..n], &theirs[..m]);

        let mut back = [0u8; 64];
        let k = cobs_decode(&theirs[..m], &mut back).expect("valid COBS");
        prop_assert_eq!(&back[..k], &raw[..]);
        let r = cobs::decode(&ours[..n], &mut back).expect("valid COBS");
        prop_assert_eq!(&back[..r.frame_size()], &raw[..]);
    }
}

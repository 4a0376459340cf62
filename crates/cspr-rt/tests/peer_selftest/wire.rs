//! The encodings against the documents' own numbers.

use crate::peers::wire::*;

#[test]
fn crc_check_value_of_the_doc() {
    // docs/protocol.md: crc16("123456789") = 0x29B1 (CRC-16/CCITT-FALSE).
    assert_eq!(crc16(b"123456789"), 0x29B1);
    assert_eq!(crc16(b""), 0xFFFF);
}

#[test]
fn cobs_vectors() {
    // Cheshire & Baker's examples (the doc's COBS).
    let cases: [(&[u8], &[u8]); 5] = [
        (&[0x00], &[0x01, 0x01]),
        (&[0x00, 0x00], &[0x01, 0x01, 0x01]),
        (&[0x11, 0x22, 0x00, 0x33], &[0x03, 0x11, 0x22, 0x02, 0x33]),
        (&[0x11, 0x22, 0x33, 0x44], &[0x05, 0x11, 0x22, 0x33, 0x44]),
        (&[0x11, 0x00, 0x00, 0x00], &[0x02, 0x11, 0x01, 0x01, 0x01]),
    ];
    for (raw, enc) in cases {
        assert_eq!(cobs_encode(raw), enc, "{raw:02X?}");
        assert_eq!(cobs_decode(enc).as_deref(), Some(raw));
    }
    // 254 non-zero bytes: one full block; 255: a second block.
    let long: Vec<u8> = (1..=254).collect();
    let enc = cobs_encode(&long);
    assert_eq!(enc.len(), 255);
    assert_eq!(enc[0], 0xFF);
    let longer: Vec<u8> = (1..=255).collect();
    let enc = cobs_encode(&longer);
    assert_eq!(&enc[255..], &[0x02, 0xFF]);
    assert_eq!(cobs_decode(&enc).unwrap(), longer);
    assert_eq!(cobs_decode(&[0x03, 0x11]), None, "code past the end");
    assert_eq!(cobs_decode(&[0x02, 0x00]), None, "zero inside");
}

#[test]
fn largest_setpoint_is_82_bytes_raw_84_on_the_wire() {
    let sp = Setpoint {
        seq: 1,
        t_us: 0,
        flags: 0,
        positions: vec![0x0101_0101; 8],
        velocities: vec![-1; 8],
    };
    let payload = setpoint_payload(&sp);
    assert_eq!(2 + payload.len() + 2, 82);
    let frame = serial_frame(SERIAL_VERSION, TYPE_SETPOINT, &payload);
    assert_eq!(frame.len(), 84);
    assert_eq!(*frame.last().unwrap(), 0);
    assert!(!frame[..83].contains(&0));
    let f = parse_serial_frame(&frame[..83], 1).unwrap();
    assert_eq!(parse_setpoint(&f.payload).unwrap(), sp);
}

#[test]
fn slcan_example_of_the_doc() {
    // docs/protocol.md: t20160F0010270000 is RPDO1 of node 1, controlword
    // 0x000F, target 10000.
    let f = parse_slcan_frame(b"t20160F0010270000").unwrap();
    assert_eq!((f.id, f.len), (0x201, 6));
    assert_eq!(u16::from_le_bytes([f.data[0], f.data[1]]), 0x000F);
    assert_eq!(i32::from_le_bytes(f.data[2..6].try_into().unwrap()), 10000);
    assert_eq!(slcan_line(&f, None), "t20160F0010270000\r");
    // A received frame with a timestamp; lower-case hex.
    let g = parse_slcan_frame(b"t18160f00102700001a2b").unwrap();
    assert_eq!((g.id, g.bytes()), (0x181, &[0x0F, 0, 0x10, 0x27, 0, 0][..]));
    assert_eq!(
        slcan_line(&CanFrame::new(0x80, &[]), Some(0x1A2B)),
        "t08001A2B\r"
    );
    for bad in [&b"t2016"[..], b"t80090", b"t2013AABB", b"tG000", b"x000"] {
        assert_eq!(
            parse_slcan_frame(bad),
            None,
            "{}",
            String::from_utf8_lossy(bad)
        );
    }
}

#[test]
fn can_frame_bits() {
    // Standard data frame, 8 bytes: 47 + 64 = 111 bits, worst case + 24 stuff bits.
    let f = CanFrame::new(0x201, &[0; 8]);
    assert_eq!(f.bits_unstuffed(), 111);
    assert_eq!(f.bits_worst_case(), 135);
    assert_eq!(CanFrame::new(0x80, &[]).bits_worst_case(), 47 + 8);
}

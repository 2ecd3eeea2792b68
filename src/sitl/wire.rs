//! MAVLink framing on datagrams: parse every frame in a received datagram
//! (MAVLink 1 and 2, with signature checks) and encode outgoing MAVLink 2
//! frames (signed when a key is set).
//!
//! Nothing a peer sends can panic here: every malformed input becomes a
//! counted [`Drop`] reason, and parsing resumes at the next start marker.

use mavlink_core::{
    calculate_crc, MAVLinkV2MessageRaw, MavHeader, MavlinkVersion, Message, SigningConfig,
    SigningData,
};

use super::dialect::MavMessage;

const STX_V1: u8 = 0xFE;
const STX_V2: u8 = 0xFD;
const IFLAG_SIGNED: u8 = 0x01;
const SIGNATURE_LEN: usize = 13;

/// Why a frame (or a stretch of bytes) was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Drop {
    /// Bytes before a start marker, or a start marker in garbage.
    Garbage,
    /// The datagram ended inside a frame.
    Truncated,
    /// The checksum does not match (or the id is unknown to the dialect).
    BadCrc,
    /// A valid frame of a message id the dialect does not know.
    UnknownId,
    /// The payload does not decode (e.g. an enum value out of range).
    BadPayload,
    /// Unsupported incompatibility flags.
    BadFlags,
    /// Signing is required and the frame is unsigned (or MAVLink 1).
    Unsigned,
    /// The signature does not verify (wrong key, replayed timestamp).
    BadSignature,
}

impl Drop {
    /// All reasons, in report order.
    pub const ALL: [Drop; 8] = [
        Drop::Garbage,
        Drop::Truncated,
        Drop::BadCrc,
        Drop::UnknownId,
        Drop::BadPayload,
        Drop::BadFlags,
        Drop::Unsigned,
        Drop::BadSignature,
    ];

    /// Short name.
    pub fn name(self) -> &'static str {
        match self {
            Drop::Garbage => "garbage",
            Drop::Truncated => "truncated",
            Drop::BadCrc => "bad_crc",
            Drop::UnknownId => "unknown_id",
            Drop::BadPayload => "bad_payload",
            Drop::BadFlags => "bad_flags",
            Drop::Unsigned => "unsigned",
            Drop::BadSignature => "bad_signature",
        }
    }

    fn index(self) -> usize {
        Drop::ALL.iter().position(|d| *d == self).unwrap_or(0)
    }
}

/// Counters of received input.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RxStats {
    /// Datagrams received.
    pub datagrams: u64,
    /// Frames decoded and handed on.
    pub frames: u64,
    /// MAVLink 1 frames among them.
    pub v1_frames: u64,
    /// Drops by reason ([`Drop::ALL`] order).
    pub dropped: [u64; 8],
}

impl RxStats {
    /// Count a drop.
    pub fn drop(&mut self, why: Drop) {
        self.dropped[why.index()] += 1;
    }

    /// Drops of one reason.
    pub fn dropped(&self, why: Drop) -> u64 {
        self.dropped[why.index()]
    }

    /// All drops.
    pub fn dropped_total(&self) -> u64 {
        self.dropped.iter().sum()
    }
}

/// One decoded frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Sender.
    pub header: MavHeader,
    /// Wire version.
    pub version: MavlinkVersion,
    /// The message.
    pub msg: MavMessage,
    /// The frame's bytes as received (for the tlog).
    pub raw: Vec<u8>,
}

/// A COMMAND_LONG whose command id the dialect does not know: decoded by
/// hand so that it can still be answered (COMMAND_ACK UNSUPPORTED).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UnknownCommand {
    /// Sender.
    pub header: MavHeader,
    /// The command id.
    pub command: u16,
    /// Addressed system.
    pub target_system: u8,
    /// Addressed component.
    pub target_component: u8,
}

/// What a datagram contained.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Parsed {
    /// Decoded frames, in order.
    pub frames: Vec<Frame>,
    /// COMMAND_LONGs with unknown command ids.
    pub unknown_commands: Vec<UnknownCommand>,
}

/// Message-signing state of one vehicle (MAVLink 2 signing, SHA-256 of the
/// key, header, payload, CRC, link id and timestamp).
pub struct Signing {
    data: SigningData,
}

impl std::fmt::Debug for Signing {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Signing { key: <secret> }")
    }
}

impl Signing {
    /// Sign outgoing frames with `key` and accept only frames signed with it.
    pub fn new(key: [u8; 32], link_id: u8) -> Self {
        Self {
            data: SigningData::from_config(SigningConfig::new(key, link_id, true, false)),
        }
    }

    /// The key of a passphrase: SHA-256 of its UTF-8 bytes (as MAVProxy's
    /// `signing setup PASSPHRASE` and MAVSDK derive it).
    pub fn key_from_passphrase(passphrase: &str) -> [u8; 32] {
        sha256(passphrase.as_bytes())
    }
}

/// Parse every frame of one datagram. Frames that fail are counted in
/// `stats` and skipped; parsing resumes at the next start marker.
pub fn parse_datagram(buf: &[u8], signing: Option<&Signing>, stats: &mut RxStats) -> Parsed {
    stats.datagrams += 1;
    let mut out = Parsed::default();
    let mut i = 0;
    let mut garbage = false;
    while i < buf.len() {
        let stx = buf[i];
        if stx != STX_V1 && stx != STX_V2 {
            garbage = true;
            i += 1;
            continue;
        }
        if garbage {
            stats.drop(Drop::Garbage);
            garbage = false;
        }
        let res = if stx == STX_V2 {
            parse_v2(&buf[i..], signing)
        } else {
            parse_v1(&buf[i..], signing)
        };
        match res {
            Ok((len, item)) => {
                match item {
                    Item::Frame(f) => {
                        stats.frames += 1;
                        if f.version == MavlinkVersion::V1 {
                            stats.v1_frames += 1;
                        }
                        out.frames.push(*f);
                    }
                    Item::UnknownCommand(c) => {
                        stats.frames += 1;
                        out.unknown_commands.push(c);
                    }
                }
                i += len;
            }
            Err((why, skip)) => {
                stats.drop(why);
                // A frame whose length is known is skipped whole; otherwise
                // resync one byte on.
                i += skip.max(1);
            }
        }
    }
    if garbage {
        stats.drop(Drop::Garbage);
    }
    out
}

enum Item {
    Frame(Box<Frame>),
    UnknownCommand(UnknownCommand),
}

type ParseResult = Result<(usize, Item), (Drop, usize)>;

fn known(id: u32) -> bool {
    MavMessage::default_message_from_id(id).is_some()
}

fn decode(
    version: MavlinkVersion,
    header: MavHeader,
    id: u32,
    payload: &[u8],
    raw: &[u8],
    len: usize,
) -> ParseResult {
    match MavMessage::parse(version, id, payload) {
        Ok(msg) => Ok((
            len,
            Item::Frame(Box::new(Frame {
                header,
                version,
                msg,
                raw: raw.to_vec(),
            })),
        )),
        Err(_) if id == 76 && payload.len() >= 30 => {
            // COMMAND_LONG with a command id outside the dialect's MAV_CMD.
            let mut p = [0u8; 33];
            p[..payload.len().min(33)].copy_from_slice(&payload[..payload.len().min(33)]);
            Ok((
                len,
                Item::UnknownCommand(UnknownCommand {
                    header,
                    command: u16::from_le_bytes([p[28], p[29]]),
                    target_system: p[30],
                    target_component: p[31],
                }),
            ))
        }
        Err(_) => Err((Drop::BadPayload, len)),
    }
}

fn parse_v1(b: &[u8], signing: Option<&Signing>) -> ParseResult {
    if b.len() < 8 {
        return Err((Drop::Truncated, b.len()));
    }
    let plen = b[1] as usize;
    let len = 6 + plen + 2;
    if b.len() < len {
        return Err((Drop::Truncated, 1));
    }
    let id = b[5] as u32;
    let crc = u16::from_le_bytes([b[6 + plen], b[7 + plen]]);
    if !known(id) {
        // The CRC cannot be checked without the id's CRC_EXTRA.
        return Err((Drop::UnknownId, len));
    }
    if calculate_crc(&b[1..6 + plen], MavMessage::extra_crc(id)) != crc {
        return Err((Drop::BadCrc, 1));
    }
    if signing.is_some() {
        return Err((Drop::Unsigned, len));
    }
    let header = MavHeader {
        sequence: b[2],
        system_id: b[3] as u32,
        component_id: b[4],
    };
    decode(
        MavlinkVersion::V1,
        header,
        id,
        &b[6..6 + plen],
        &b[..len],
        len,
    )
}

fn parse_v2(b: &[u8], signing: Option<&Signing>) -> ParseResult {
    if b.len() < 12 {
        return Err((Drop::Truncated, b.len()));
    }
    let plen = b[1] as usize;
    let iflags = b[2];
    if iflags & !0x01 != 0 {
        return Err((Drop::BadFlags, 1));
    }
    let signed = iflags & IFLAG_SIGNED != 0;
    let len = 10 + plen + 2 + if signed { SIGNATURE_LEN } else { 0 };
    if b.len() < len {
        return Err((Drop::Truncated, 1));
    }
    let id = u32::from_le_bytes([b[7], b[8], b[9], 0]);
    let crc = u16::from_le_bytes([b[10 + plen], b[11 + plen]]);
    if !known(id) {
        return Err((Drop::UnknownId, len));
    }
    if calculate_crc(&b[1..10 + plen], MavMessage::extra_crc(id)) != crc {
        return Err((Drop::BadCrc, 1));
    }
    if let Some(s) = signing {
        if !signed {
            return Err((Drop::Unsigned, len));
        }
        let mut raw = MAVLinkV2MessageRaw::new();
        raw.as_mut_slice()[..len].copy_from_slice(&b[..len]);
        if !s.data.verify_signature(&raw) {
            return Err((Drop::BadSignature, len));
        }
    }
    let header = MavHeader {
        sequence: b[4],
        system_id: b[5] as u32,
        component_id: b[6],
    };
    decode(
        MavlinkVersion::V2,
        header,
        id,
        &b[10..10 + plen],
        &b[..len],
        len,
    )
}

/// Encode one MAVLink 2 frame (signed if `signing` is given).
pub fn encode(header: MavHeader, msg: &MavMessage, signing: Option<&Signing>) -> Vec<u8> {
    let mut raw = MAVLinkV2MessageRaw::new();
    match signing {
        Some(s) => {
            raw.serialize_message_for_signing(header, msg);
            s.data.sign_message(&mut raw);
        }
        None => raw.serialize_message(header, msg),
    }
    raw.raw_bytes().to_vec()
}

/// Encode a COMMAND_ACK for a command id the dialect does not know (its
/// `MavCmd` enum cannot hold it), by hand.
pub fn encode_unknown_command_ack(
    header: MavHeader,
    command: u16,
    result: u8,
    target_system: u8,
    target_component: u8,
    signing: Option<&Signing>,
) -> Vec<u8> {
    // COMMAND_ACK (77): command u16, result u8, progress u8,
    // result_param2 i32, target_system u8, target_component u8.
    let mut payload = vec![0u8; 10];
    payload[..2].copy_from_slice(&command.to_le_bytes());
    payload[2] = result;
    payload[8] = target_system;
    payload[9] = target_component;
    while payload.len() > 1 && payload.last() == Some(&0) {
        payload.pop();
    }
    let plen = payload.len();
    let mut f = vec![
        STX_V2,
        plen as u8,
        if signing.is_some() { IFLAG_SIGNED } else { 0 },
        0,
        header.sequence,
        header.system_id as u8,
        header.component_id,
        77,
        0,
        0,
    ];
    f.extend_from_slice(&payload);
    let crc = calculate_crc(&f[1..], MavMessage::extra_crc(77));
    f.extend_from_slice(&crc.to_le_bytes());
    if let Some(s) = signing {
        f.extend_from_slice(&[0u8; SIGNATURE_LEN]);
        let mut raw = MAVLinkV2MessageRaw::new();
        raw.as_mut_slice()[..f.len()].copy_from_slice(&f);
        s.data.sign_message(&mut raw);
        return raw.raw_bytes().to_vec();
    }
    f
}

/// SHA-256 (FIPS 180-4), for deriving a signing key from a passphrase.
pub fn sha256(data: &[u8]) -> [u8; 32] {
    const K: [u32; 64] = [
        0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4,
        0xab1c5ed5, 0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe,
        0x9bdc06a7, 0xc19bf174, 0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f,
        0x4a7484aa, 0x5cb0a9dc, 0x76f988da, 0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7,
        0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967, 0x27b70a85, 0x2e1b2138, 0x4d2c6dfc,
        0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85, 0xa2bfe8a1, 0xa81a664b,
        0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070, 0x19a4c116,
        0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
        0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7,
        0xc67178f2,
    ];
    let mut h: [u32; 8] = [
        0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a, 0x510e527f, 0x9b05688c, 0x1f83d9ab,
        0x5be0cd19,
    ];
    let mut msg = data.to_vec();
    let bits = (data.len() as u64).wrapping_mul(8);
    msg.push(0x80);
    while msg.len() % 64 != 56 {
        msg.push(0);
    }
    msg.extend_from_slice(&bits.to_be_bytes());
    for chunk in msg.chunks_exact(64) {
        let mut w = [0u32; 64];
        for (i, c) in chunk.chunks_exact(4).enumerate() {
            w[i] = u32::from_be_bytes([c[0], c[1], c[2], c[3]]);
        }
        for i in 16..64 {
            let s0 = w[i - 15].rotate_right(7) ^ w[i - 15].rotate_right(18) ^ (w[i - 15] >> 3);
            let s1 = w[i - 2].rotate_right(17) ^ w[i - 2].rotate_right(19) ^ (w[i - 2] >> 10);
            w[i] = w[i - 16]
                .wrapping_add(s0)
                .wrapping_add(w[i - 7])
                .wrapping_add(s1);
        }
        let mut v = h;
        for i in 0..64 {
            let s1 = v[4].rotate_right(6) ^ v[4].rotate_right(11) ^ v[4].rotate_right(25);
            let ch = (v[4] & v[5]) ^ (!v[4] & v[6]);
            let t1 = v[7]
                .wrapping_add(s1)
                .wrapping_add(ch)
                .wrapping_add(K[i])
                .wrapping_add(w[i]);
            let s0 = v[0].rotate_right(2) ^ v[0].rotate_right(13) ^ v[0].rotate_right(22);
            let maj = (v[0] & v[1]) ^ (v[0] & v[2]) ^ (v[1] & v[2]);
            let t2 = s0.wrapping_add(maj);
            v = [
                t1.wrapping_add(t2),
                v[0],
                v[1],
                v[2],
                v[3].wrapping_add(t1),
                v[4],
                v[5],
                v[6],
            ];
        }
        for (a, b) in h.iter_mut().zip(v) {
            *a = a.wrapping_add(b);
        }
    }
    let mut out = [0u8; 32];
    for (i, x) in h.iter().enumerate() {
        out[4 * i..4 * i + 4].copy_from_slice(&x.to_be_bytes());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sitl::dialect::morphwing::*;

    fn hb() -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 393216,
            mavtype: MavType::MAV_TYPE_FIXED_WING,
            autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
            base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        })
    }

    fn header() -> MavHeader {
        MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: 7,
        }
    }

    #[test]
    fn sha256_known_answers() {
        let hex = |b: [u8; 32]| b.iter().map(|x| format!("{x:02x}")).collect::<String>();
        assert_eq!(
            hex(sha256(b"")),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
        );
        assert_eq!(
            hex(sha256(b"abc")),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        let long = b"abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq";
        assert_eq!(
            hex(sha256(long)),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1"
        );
    }

    #[test]
    fn round_trip_several_frames_in_one_datagram() {
        let mut d = encode(header(), &hb(), None);
        d.extend(encode(header(), &hb(), None));
        let mut st = RxStats::default();
        let p = parse_datagram(&d, None, &mut st);
        assert_eq!(p.frames.len(), 2);
        assert_eq!(p.frames[0].msg, hb());
        assert_eq!(p.frames[0].header, header());
        assert_eq!(st.dropped_total(), 0);
    }

    #[test]
    fn corrupted_truncated_and_garbage_are_counted_not_fatal() {
        let good = encode(header(), &hb(), None);
        let mut st = RxStats::default();
        // Bad CRC.
        let mut bad = good.clone();
        let n = bad.len();
        bad[n - 1] ^= 0xff;
        assert!(parse_datagram(&bad, None, &mut st).frames.is_empty());
        assert_eq!(st.dropped(Drop::BadCrc), 1);
        // Truncated at every length.
        for k in 0..good.len() {
            let p = parse_datagram(&good[..k], None, &mut st);
            assert!(p.frames.is_empty());
        }
        assert!(st.dropped(Drop::Truncated) > 0);
        // Garbage around a good frame.
        let mut g = vec![1, 2, 3, 0xFD];
        g.extend(&good);
        g.extend([9, 9]);
        let p = parse_datagram(&g, None, &mut st);
        assert_eq!(p.frames.len(), 1);
        assert!(st.dropped(Drop::Garbage) > 0);
    }

    #[test]
    fn v1_frames_are_accepted() {
        let mut raw = mavlink_core::MAVLinkV1MessageRaw::new();
        raw.serialize_message(header(), &hb());
        let mut st = RxStats::default();
        let p = parse_datagram(raw.raw_bytes(), None, &mut st);
        assert_eq!(p.frames.len(), 1);
        assert_eq!(p.frames[0].version, MavlinkVersion::V1);
        assert_eq!(st.v1_frames, 1);
    }

    #[test]
    fn unknown_command_ids_are_decoded_by_hand() {
        let cmd = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            command: MavCmd::MAV_CMD_DO_SET_MODE,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        });
        let mut f = encode(header(), &cmd, None);
        // Patch the command id to 31999 (unknown) and fix the CRC.
        let plen = f[1] as usize;
        assert!(plen >= 30);
        f[10 + 28..10 + 30].copy_from_slice(&31999u16.to_le_bytes());
        let crc = calculate_crc(&f[1..10 + plen], MavMessage::extra_crc(76));
        f[10 + plen..12 + plen].copy_from_slice(&crc.to_le_bytes());
        let mut st = RxStats::default();
        let p = parse_datagram(&f, None, &mut st);
        assert_eq!(p.unknown_commands.len(), 1);
        assert_eq!(p.unknown_commands[0].command, 31999);
        let ack = encode_unknown_command_ack(header(), 31999, 3, 255, 190, None);
        // The hand-made ACK is a valid frame (command id unknown to MavCmd
        // itself, so it decodes as an unknown command … of COMMAND_ACK: a
        // BadPayload drop, but its CRC checks).
        let mut st2 = RxStats::default();
        let _ = parse_datagram(&ack, None, &mut st2);
        assert_eq!(st2.dropped(Drop::BadCrc), 0);
    }

    #[test]
    fn signing_rejects_unsigned_and_wrong_keys() {
        let key = Signing::key_from_passphrase("morphwing");
        let tx = Signing::new(key, 1);
        let rx = Signing::new(key, 0);
        let signed = encode(header(), &hb(), Some(&tx));
        let mut st = RxStats::default();
        assert_eq!(parse_datagram(&signed, Some(&rx), &mut st).frames.len(), 1);
        let unsigned = encode(header(), &hb(), None);
        assert!(parse_datagram(&unsigned, Some(&rx), &mut st)
            .frames
            .is_empty());
        assert_eq!(st.dropped(Drop::Unsigned), 1);
        let wrong = Signing::new(Signing::key_from_passphrase("other"), 1);
        let bad = encode(header(), &hb(), Some(&wrong));
        assert!(parse_datagram(&bad, Some(&rx), &mut st).frames.is_empty());
        assert_eq!(st.dropped(Drop::BadSignature), 1);
        // A replay of the accepted frame is refused (timestamp not newer).
        assert!(parse_datagram(&signed, Some(&rx), &mut st)
            .frames
            .is_empty());
    }
}

//! NMEA 0183 framing for AIS: `!xxVDM`/`!xxVDO` sentences from any talker, checksums, NMEA 4
//! tag blocks (`\s:…,c:…*hh\`), `$PGHP` time tags, and reassembly of multi-fragment messages.
//!
//! [`NmeaDecoder::feed_line`] takes one line at a time and never allocates on the hot path: the
//! payload bits live in buffers reused from sentence to sentence. Every line that does not
//! yield a message is counted by [`Reject`] reason in [`DecodeStats`].

use crate::bits::BitBuf;
use crate::message::{self, AisMessage, DecodeError};
use seaway_core::time::{self, UnixMs};
use serde::Serialize;
use std::collections::BTreeMap;

/// Why a line or sentence yielded no message. The names are a stable interface (`--json`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Reject {
    /// Not an NMEA sentence at all (no `!` or `$`, binary noise, a CSV row…).
    NotNmea,
    /// An NMEA sentence other than VDM/VDO and PGHP (e.g. `$GPGGA`).
    UnsupportedSentence,
    /// No `*hh` checksum.
    MissingChecksum,
    /// The checksum does not match the sentence.
    BadChecksum,
    /// Wrong number of fields, or a field that is not a number where one is required.
    Malformed,
    /// A tag block that is not closed or whose checksum fails.
    BadTagBlock,
    /// A payload character outside the six-bit armouring alphabet, or fill bits above 5.
    BadPayload,
    /// A later fragment without its predecessors.
    FragmentOutOfOrder,
    /// A multi-fragment message that never completed (superseded or too old).
    StaleFragment,
    /// A complete payload shorter than its message type needs.
    TooShort,
    /// Message type 0 or above 27.
    UnknownType,
}

impl Reject {
    pub const ALL: [Reject; 11] = [
        Reject::NotNmea,
        Reject::UnsupportedSentence,
        Reject::MissingChecksum,
        Reject::BadChecksum,
        Reject::Malformed,
        Reject::BadTagBlock,
        Reject::BadPayload,
        Reject::FragmentOutOfOrder,
        Reject::StaleFragment,
        Reject::TooShort,
        Reject::UnknownType,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Reject::NotNmea => "not_nmea",
            Reject::UnsupportedSentence => "unsupported_sentence",
            Reject::MissingChecksum => "missing_checksum",
            Reject::BadChecksum => "bad_checksum",
            Reject::Malformed => "malformed",
            Reject::BadTagBlock => "bad_tag_block",
            Reject::BadPayload => "bad_payload",
            Reject::FragmentOutOfOrder => "fragment_out_of_order",
            Reject::StaleFragment => "stale_fragment",
            Reject::TooShort => "too_short",
            Reject::UnknownType => "unknown_type",
        }
    }
}

/// Counters of one decoding pass.
#[derive(Debug, Clone, Default)]
pub struct DecodeStats {
    /// Lines read, blank and comment lines included.
    pub lines: u64,
    /// VDM/VDO sentences with a valid checksum, by talker ID (`AI`, `BS`, `AB`…).
    talkers: Vec<([u8; 2], u64)>,
    /// Complete messages decoded, by message type (index 1–27).
    pub messages_by_type: [u64; 28],
    rejected: [u64; Reject::ALL.len()],
    /// `$PGHP` time tags and NMEA 4 tag blocks that carried a time.
    pub time_tags: u64,
}

impl DecodeStats {
    pub fn reject(&mut self, r: Reject) {
        self.rejected[r as usize] += 1;
    }

    pub fn rejected(&self, r: Reject) -> u64 {
        self.rejected[r as usize]
    }

    pub fn sentences(&self) -> u64 {
        self.talkers.iter().map(|t| t.1).sum()
    }

    pub fn messages(&self) -> u64 {
        self.messages_by_type.iter().sum()
    }

    fn count_talker(&mut self, t: [u8; 2]) {
        match self.talkers.iter_mut().find(|e| e.0 == t) {
            Some(e) => e.1 += 1,
            None => self.talkers.push((t, 1)),
        }
    }

    pub fn sentences_by_talker(&self) -> BTreeMap<String, u64> {
        self.talkers
            .iter()
            .map(|(t, n)| (String::from_utf8_lossy(t).into_owned(), *n))
            .collect()
    }

    pub fn messages_map(&self) -> BTreeMap<String, u64> {
        (1..28)
            .filter(|&t| self.messages_by_type[t] > 0)
            .map(|t| (t.to_string(), self.messages_by_type[t]))
            .collect()
    }

    pub fn rejected_map(&self) -> BTreeMap<String, u64> {
        Reject::ALL
            .iter()
            .filter(|r| self.rejected(**r) > 0)
            .map(|r| (r.name().to_string(), self.rejected(*r)))
            .collect()
    }

    pub fn merge(&mut self, o: &DecodeStats) {
        self.lines += o.lines;
        for (t, n) in &o.talkers {
            match self.talkers.iter_mut().find(|e| e.0 == *t) {
                Some(e) => e.1 += n,
                None => self.talkers.push((*t, *n)),
            }
        }
        for i in 0..28 {
            self.messages_by_type[i] += o.messages_by_type[i];
        }
        for i in 0..self.rejected.len() {
            self.rejected[i] += o.rejected[i];
        }
        self.time_tags += o.time_tags;
    }

    /// The counters as the JSON summary keys (`lines`, `sentences`, `messages`, `rejected`…).
    pub fn summary(&self) -> DecodeSummary {
        DecodeSummary {
            lines: self.lines,
            sentences: self.sentences(),
            sentences_by_talker: self.sentences_by_talker(),
            messages: self.messages_map(),
            messages_total: self.messages(),
            rejected: self.rejected_map(),
            time_tags: self.time_tags,
        }
    }
}

/// Serialisable view of [`DecodeStats`].
#[derive(Debug, Clone, Serialize, serde::Deserialize, Default, PartialEq)]
pub struct DecodeSummary {
    pub lines: u64,
    pub sentences: u64,
    pub sentences_by_talker: BTreeMap<String, u64>,
    pub messages: BTreeMap<String, u64>,
    pub messages_total: u64,
    pub rejected: BTreeMap<String, u64>,
    pub time_tags: u64,
}

/// A decoded message with what the framing told about it.
#[derive(Debug, Clone, PartialEq)]
pub struct Decoded {
    pub message: AisMessage,
    /// Receive time from a tag block `c:` or a preceding `$PGHP`, when the stream has one.
    pub time_ms: Option<UnixMs>,
    pub talker: [u8; 2],
    /// Radio channel (`A`, `B`, or 0 when empty).
    pub channel: u8,
    /// `true` for VDO (own ship).
    pub own_ship: bool,
}

struct Pending {
    channel: u8,
    seq: u8,
    total: u8,
    next: u8,
    started_line: u64,
    time_ms: Option<UnixMs>,
    talker: [u8; 2],
    own: bool,
    bits: BitBuf,
}

/// Streaming NMEA AIS decoder.
pub struct NmeaDecoder {
    stats: DecodeStats,
    pending: Vec<Pending>,
    spare: Vec<BitBuf>,
    single: BitBuf,
    /// Time from the last `$PGHP` line, applied to the next sentence.
    pghp_time: Option<UnixMs>,
    /// A fragment set older than this many lines is dropped as stale.
    pub max_fragment_age_lines: u64,
}

impl Default for NmeaDecoder {
    fn default() -> Self {
        Self::new()
    }
}

#[inline]
fn hex(c: u8) -> Option<u8> {
    match c {
        b'0'..=b'9' => Some(c - b'0'),
        b'A'..=b'F' => Some(c - b'A' + 10),
        b'a'..=b'f' => Some(c - b'a' + 10),
        _ => None,
    }
}

/// Checks `body*hh` (body excludes the leading `!`/`$`); returns the body before `*`.
#[inline]
fn checked(s: &[u8]) -> Result<&[u8], Reject> {
    let star = match memrchr(b'*', s) {
        Some(i) => i,
        None => return Err(Reject::MissingChecksum),
    };
    let body = &s[..star];
    let hx = &s[star + 1..];
    if hx.len() < 2 {
        return Err(Reject::MissingChecksum);
    }
    let want = match (hex(hx[0]), hex(hx[1])) {
        (Some(a), Some(b)) => (a << 4) | b,
        _ => return Err(Reject::BadChecksum),
    };
    let got = body.iter().fold(0u8, |a, &c| a ^ c);
    if got == want {
        Ok(body)
    } else {
        Err(Reject::BadChecksum)
    }
}

#[inline]
fn memrchr(c: u8, s: &[u8]) -> Option<usize> {
    s.iter().rposition(|&b| b == c)
}

fn parse_uint(f: &[u8]) -> Option<u64> {
    if f.is_empty() || f.len() > 18 {
        return None;
    }
    let mut v = 0u64;
    for &c in f {
        if !c.is_ascii_digit() {
            return None;
        }
        v = v * 10 + u64::from(c - b'0');
    }
    Some(v)
}

impl NmeaDecoder {
    pub fn new() -> Self {
        Self {
            stats: DecodeStats::default(),
            pending: Vec::new(),
            spare: Vec::new(),
            single: BitBuf::default(),
            pghp_time: None,
            max_fragment_age_lines: 50,
        }
    }

    pub fn stats(&self) -> &DecodeStats {
        &self.stats
    }

    /// Ends the stream: fragment sets still open count as stale.
    pub fn finish(&mut self) -> DecodeStats {
        for p in self.pending.drain(..) {
            self.stats.reject(Reject::StaleFragment);
            self.spare.push(p.bits);
        }
        std::mem::take(&mut self.stats)
    }

    /// Feeds one line (with or without its line ending). Returns a message when the line
    /// completed one; otherwise the line was a tag, a fragment, blank, or a counted rejection.
    pub fn feed_line(&mut self, line: &[u8]) -> Option<Decoded> {
        self.stats.lines += 1;
        match self.line(line) {
            Ok(d) => d,
            Err(r) => {
                self.stats.reject(r);
                None
            }
        }
    }

    /// A line's sentence with its framing taken off (whitespace, a tag block, a receive-time
    /// prefix) and the tag block's time; `None` for lines with no sentence (blank, comments,
    /// `$PGHP` time tags, whose time is kept for the next sentence).
    #[inline]
    fn sentence<'a>(&mut self, mut line: &'a [u8]) -> Result<Option<Sentence<'a>>, Reject> {
        while let [rest @ .., b'\r' | b'\n' | b' ' | b'\t'] = line {
            line = rest;
        }
        while let [b' ' | b'\t', rest @ ..] = line {
            line = rest;
        }
        if line.is_empty() || line[0] == b'#' {
            return Ok(None);
        }
        let mut tag_time = None;
        if line[0] == b'\\' {
            let close = line[1..]
                .iter()
                .position(|&c| c == b'\\')
                .ok_or(Reject::BadTagBlock)?
                + 1;
            let tag = checked(&line[1..close]).map_err(|_| Reject::BadTagBlock)?;
            tag_time = parse_tag_time(tag);
            if tag_time.is_some() {
                self.stats.time_tags += 1;
            }
            line = &line[close + 1..];
            if line.is_empty() {
                return Ok(None);
            }
        }
        match line[0] {
            b'!' => {}
            b'$' => {
                if line.len() >= 5 && &line[1..5] == b"PGHP" {
                    let body = checked(&line[1..])?;
                    self.pghp_time = Some(parse_pghp(body).ok_or(Reject::Malformed)?);
                    self.stats.time_tags += 1;
                    return Ok(None);
                }
                if line.len() >= 6 && (&line[3..6] == b"VDM" || &line[3..6] == b"VDO") {
                    // `$` framing of VDM is non-standard but seen in the wild.
                } else if line.len() >= 6
                    && line[1..]
                        .iter()
                        .take(6)
                        .all(|c| c.is_ascii_alphanumeric() || *c == b',')
                {
                    return Err(Reject::UnsupportedSentence);
                } else {
                    return Err(Reject::NotNmea);
                }
            }
            _ => {
                // Some logs prefix each line with a receive timestamp; find the sentence.
                match line.iter().position(|&c| c == b'!') {
                    Some(i) if line.len() > i + 6 && &line[i + 3..i + 5] == b"VD" => {
                        line = &line[i..]
                    }
                    _ => return Err(Reject::NotNmea),
                }
            }
        }
        Ok(Some((line, tag_time)))
    }

    fn line(&mut self, line: &[u8]) -> Result<Option<Decoded>, Reject> {
        let Some((line, tag_time)) = self.sentence(line)? else {
            return Ok(None);
        };
        if line.len() < 7 {
            return Err(Reject::NotNmea);
        }
        let formatter = &line[3..6];
        if formatter != b"VDM" && formatter != b"VDO" {
            return Err(Reject::UnsupportedSentence);
        }
        let body = checked(&line[1..])?;
        let talker = [body[0], body[1]];
        let own = formatter == b"VDO";
        // Fields: VDM, count, index, seq, channel, payload, fill.
        let mut fields = [&[][..]; 7];
        let mut n = 0;
        for f in body.split(|&c| c == b',') {
            if n == 7 {
                return Err(Reject::Malformed);
            }
            fields[n] = f;
            n += 1;
        }
        if n != 7 {
            return Err(Reject::Malformed);
        }
        self.stats.count_talker(talker);
        let total = parse_uint(fields[1])
            .filter(|v| (1..=9).contains(v))
            .ok_or(Reject::Malformed)? as u8;
        let index = parse_uint(fields[2])
            .filter(|v| (1..=9).contains(v))
            .ok_or(Reject::Malformed)? as u8;
        if index > total {
            return Err(Reject::Malformed);
        }
        let seq = if fields[3].is_empty() {
            0
        } else {
            parse_uint(fields[3])
                .filter(|v| *v <= 9)
                .ok_or(Reject::Malformed)? as u8
                + 1
        };
        let channel = fields[4].first().copied().unwrap_or(0);
        let fill = parse_uint(fields[6])
            .filter(|v| *v <= 5)
            .ok_or(Reject::BadPayload)? as usize;
        let payload = fields[5];
        let time_ms = tag_time.or_else(|| self.pghp_time.take());

        if total == 1 {
            self.single.clear();
            if !self.single.push_armored(payload, fill) {
                return Err(Reject::BadPayload);
            }
            let msg = decode_counted(&self.single, &mut self.stats)?;
            return Ok(Some(Decoded {
                message: msg,
                time_ms,
                talker,
                channel,
                own_ship: own,
            }));
        }
        let f = Fragment {
            total,
            index,
            seq,
            channel,
            fill,
            talker,
            own,
        };
        self.reassemble(&f, payload, time_ms)
    }

    /// One fragment of a multi-sentence message: starts, continues or completes the set on its
    /// channel and sequence id, dropping sets too old to complete; the message when complete.
    fn reassemble(
        &mut self,
        f: &Fragment,
        payload: &[u8],
        time_ms: Option<UnixMs>,
    ) -> Result<Option<Decoded>, Reject> {
        let line_no = self.stats.lines;
        let max_age = self.max_fragment_age_lines;
        // Sweep fragment sets too old to complete.
        let mut i = 0;
        while i < self.pending.len() {
            if line_no - self.pending[i].started_line > max_age {
                let p = self.pending.swap_remove(i);
                self.spare.push(p.bits);
                self.stats.reject(Reject::StaleFragment);
            } else {
                i += 1;
            }
        }
        let slot = self
            .pending
            .iter()
            .position(|p| p.channel == f.channel && p.seq == f.seq);
        if f.index == 1 {
            if let Some(s) = slot {
                // A new first fragment supersedes an unfinished set on the same key.
                let p = self.pending.swap_remove(s);
                self.spare.push(p.bits);
                self.stats.reject(Reject::StaleFragment);
            }
            let mut bits = self.spare.pop().unwrap_or_default();
            bits.clear();
            if !bits.push_armored(payload, f.fill) {
                self.spare.push(bits);
                return Err(Reject::BadPayload);
            }
            self.pending.push(Pending {
                channel: f.channel,
                seq: f.seq,
                total: f.total,
                next: 2,
                started_line: line_no,
                time_ms,
                talker: f.talker,
                own: f.own,
                bits,
            });
            return Ok(None);
        }
        let s = match slot {
            Some(s) if self.pending[s].next == f.index && self.pending[s].total == f.total => s,
            Some(s) => {
                let p = self.pending.swap_remove(s);
                self.spare.push(p.bits);
                self.stats.reject(Reject::StaleFragment);
                return Err(Reject::FragmentOutOfOrder);
            }
            None => return Err(Reject::FragmentOutOfOrder),
        };
        if !self.pending[s].bits.push_armored(payload, f.fill) {
            let p = self.pending.swap_remove(s);
            self.spare.push(p.bits);
            return Err(Reject::BadPayload);
        }
        self.pending[s].next += 1;
        if f.index < f.total {
            return Ok(None);
        }
        let p = self.pending.swap_remove(s);
        let res = decode_counted(&p.bits, &mut self.stats);
        let out = res.map(|m| {
            Some(Decoded {
                message: m,
                time_ms: p.time_ms.or(time_ms),
                talker: p.talker,
                channel: p.channel,
                own_ship: p.own,
            })
        });
        self.spare.push(p.bits);
        out
    }
}

/// A sentence without its framing, and the receive time its tag block gave.
type Sentence<'a> = (&'a [u8], Option<UnixMs>);

/// The header of one VDM/VDO sentence: which fragment of which set it is.
struct Fragment {
    total: u8,
    index: u8,
    seq: u8,
    channel: u8,
    fill: usize,
    talker: [u8; 2],
    own: bool,
}

fn decode_counted(bits: &BitBuf, stats: &mut DecodeStats) -> Result<AisMessage, Reject> {
    match message::decode(bits) {
        Ok(m) => {
            stats.messages_by_type[m.header().msg_type as usize] += 1;
            Ok(m)
        }
        Err(DecodeError::TooShort) => Err(Reject::TooShort),
        Err(DecodeError::UnknownType) => Err(Reject::UnknownType),
    }
}

/// `c:` of a tag block: Unix seconds (or milliseconds, when the value is that large).
fn parse_tag_time(tag: &[u8]) -> Option<UnixMs> {
    for field in tag.split(|&c| c == b',') {
        if let [b'c', b':', v @ ..] = field {
            let n = parse_uint(v)? as i64;
            return Some(if n > 100_000_000_000 { n } else { n * 1000 });
        }
    }
    None
}

/// `PGHP,1,yyyy,mm,dd,hh,mm,ss,ms,…` (Gatehouse time tag) to Unix milliseconds.
fn parse_pghp(body: &[u8]) -> Option<UnixMs> {
    let mut f = body.split(|&c| c == b',');
    f.next()?; // PGHP
    if f.next()? != b"1" {
        return None;
    }
    let mut v = [0u64; 7];
    for slot in v.iter_mut() {
        *slot = parse_uint(f.next()?)?;
    }
    time::from_fields(
        v[0] as i32,
        v[1] as u32,
        v[2] as u32,
        v[3] as u32,
        v[4] as u32,
        v[5] as u32,
        v[6] as u32,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::message::AisMessage;

    #[test]
    fn single_sentence_with_any_talker() {
        let mut d = NmeaDecoder::new();
        let m = d
            .feed_line(b"!BSVDM,1,1,,A,13:WB@0vC2PmgjpP`WO=DbdF0<0U,0*5D\r\n")
            .expect("decodes");
        assert_eq!(&m.talker, b"BS");
        assert!(matches!(m.message, AisMessage::Position(_)));
        assert_eq!(d.stats().sentences_by_talker()["BS"], 1);
    }

    #[test]
    fn checksum_and_garbage_are_counted() {
        let mut d = NmeaDecoder::new();
        assert!(d
            .feed_line(b"!AIVDM,1,1,,A,15RTgt0PAso;90TKcjM8h6g208CQ,0*4B")
            .is_none());
        assert!(d.feed_line(b"hello world").is_none());
        assert!(d
            .feed_line(b"$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47")
            .is_none());
        assert!(d
            .feed_line(b"!AIVDM,1,1,,A,15RTgt0PAso;90TKcjM8h6g208CQ,0")
            .is_none());
        assert!(d.feed_line(b"").is_none());
        let s = d.finish();
        assert_eq!(s.rejected(Reject::BadChecksum), 1);
        assert_eq!(s.rejected(Reject::NotNmea), 1);
        assert_eq!(s.rejected(Reject::UnsupportedSentence), 1);
        assert_eq!(s.rejected(Reject::MissingChecksum), 1);
        assert_eq!(s.lines, 5);
    }

    #[test]
    fn fragments_reassemble_and_orphans_are_rejected() {
        let mut d = NmeaDecoder::new();
        // From gpsd_sample.aivdm: a type 5 in two fragments.
        assert!(d
            .feed_line(
                b"!AIVDM,2,1,1,A,55?MbV02;H;s<HtKR20EHE:0@T4@Dn2222222216L961O5Gf0NSQEp6ClRp8,0*1C"
            )
            .is_none());
        let m = d
            .feed_line(b"!AIVDM,2,2,1,A,88888888880,2*25")
            .expect("second fragment completes");
        match m.message {
            AisMessage::Static { header, report } => {
                assert_eq!(header.mmsi, 351_759_000);
                assert_eq!(report.shipname.as_deref(), Some("EVER DIADEM"));
            }
            other => panic!("{other:?}"),
        }
        assert!(d.feed_line(b"!AIVDM,2,2,1,B,00000000000,2*26").is_none());
        assert_eq!(d.stats().rejected(Reject::FragmentOutOfOrder), 1);
    }

    #[test]
    fn pghp_and_tag_block_times() {
        let mut d = NmeaDecoder::new();
        assert!(d
            .feed_line(b"$PGHP,1,2010,6,11,11,46,11,929,244,0,,1,72*21")
            .is_none());
        let m = d
            .feed_line(b"!AIVDM,1,1,,A,15RTgt0PAso;90TKcjM8h6g208CQ,0*4A")
            .unwrap();
        assert_eq!(m.time_ms, time::from_fields(2010, 6, 11, 11, 46, 11, 929));
        let line = b"\\s:2573345,c:1241544035*08\\!AIVDM,1,1,,A,15RTgt0PAso;90TKcjM8h6g208CQ,0*4A";
        let m = d.feed_line(line).unwrap();
        assert_eq!(m.time_ms, Some(1_241_544_035_000));
        let m = d
            .feed_line(b"!AIVDM,1,1,,A,15RTgt0PAso;90TKcjM8h6g208CQ,0*4A")
            .unwrap();
        assert_eq!(m.time_ms, None, "a PGHP time is used once");
    }

    #[test]
    fn a_superseded_fragment_set_is_stale() {
        let mut d = NmeaDecoder::new();
        d.feed_line(
            b"!AIVDM,2,1,1,A,55?MbV02;H;s<HtKR20EHE:0@T4@Dn2222222216L961O5Gf0NSQEp6ClRp8,0*1C",
        );
        d.feed_line(
            b"!AIVDM,2,1,1,A,55?MbV02;H;s<HtKR20EHE:0@T4@Dn2222222216L961O5Gf0NSQEp6ClRp8,0*1C",
        );
        assert!(d.feed_line(b"!AIVDM,2,2,1,A,88888888880,2*25").is_some());
        assert_eq!(d.finish().rejected(Reject::StaleFragment), 1);
    }
}

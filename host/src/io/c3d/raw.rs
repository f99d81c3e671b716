//! A bounded reader of the C3D sections: the header, the parameters, and the data section's
//! words.
//!
//! Every offset is checked against the buffer and only what the file holds is allocated, so a
//! corrupt header cannot make the reader allocate more than the file's size or index past it;
//! numbers are read in the file's processor format (Intel, DEC, MIPS). [`super::read_c3d`]
//! checks the header and parameters against each other and the file before it decodes the data
//! section ([`read_data`]), then scales what it decoded to SI units.

use std::collections::HashMap;

/// Byte order and float format of the file (third byte of the parameter section).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Processor {
    /// Little-endian IEEE (0x54).
    Intel,
    /// Little-endian words, DEC F-floating (0x55).
    Dec,
    /// Big-endian IEEE (0x56).
    Mips,
}

impl Processor {
    fn from_byte(byte: u8) -> Option<Self> {
        match byte {
            0x54 => Some(Processor::Intel),
            0x55 => Some(Processor::Dec),
            0x56 => Some(Processor::Mips),
            _ => None,
        }
    }

    fn u16(self, b: [u8; 2]) -> u16 {
        match self {
            Processor::Mips => u16::from_be_bytes(b),
            _ => u16::from_le_bytes(b),
        }
    }

    fn i16(self, b: [u8; 2]) -> i16 {
        match self {
            Processor::Mips => i16::from_be_bytes(b),
            _ => i16::from_le_bytes(b),
        }
    }

    fn f32(self, b: [u8; 4]) -> f32 {
        match self {
            Processor::Intel => f32::from_le_bytes(b),
            Processor::Mips => f32::from_be_bytes(b),
            // DEC F-floating: the two 16-bit words are swapped, and with its exponent bias of
            // 128 and 0.1f mantissa the IEEE reading of the same bits is 4 times too large.
            Processor::Dec => f32::from_le_bytes([b[2], b[3], b[0], b[1]]) / 4.0,
        }
    }
}

/// The words of the 512-byte header that genu needs.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Header {
    /// Byte order of the file.
    pub processor: Processor,
    /// 1-based block where the parameter section starts.
    pub parameter_block: usize,
    /// 1-based block where the data section starts.
    pub data_block: usize,
    /// Points (markers) per frame.
    pub point_count: usize,
    /// Analog samples per point frame, all channels together.
    pub analog_per_frame: usize,
    /// Analog samples per channel per point frame.
    pub analog_per_channel: usize,
    /// First and last frame numbers.
    pub first_frame: usize,
    /// Last frame number (16-bit; long files use TRIAL:ACTUAL_END_FIELD).
    pub last_frame: usize,
    /// POINT scale; ≤ 0 means float storage.
    pub scale: f32,
    /// Point frame rate.
    pub rate_hz: f32,
}

impl Header {
    /// Whether data are stored as floats (else 16-bit integers): the header's scale is ≤ 0.
    pub fn is_float(&self) -> bool {
        self.scale <= 0.0
    }

    /// Bytes of one point frame with its analog samples in the data section.
    pub fn bytes_per_frame(&self) -> usize {
        let (point, analog) = if self.is_float() { (16, 4) } else { (8, 2) };
        self.point_count * point + self.analog_per_frame * analog
    }

    /// Byte offset of the data section.
    pub fn data_offset(&self) -> usize {
        512 * (self.data_block - 1)
    }
}

/// Why a header could not be used: the category and a sentence for the message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum HeaderFault {
    /// The bytes are not a C3D file.
    NotC3d(String),
    /// The file ends before a section the header points to.
    Truncated(String),
    /// The header is inconsistent.
    Corrupt(String),
}

/// Reads and checks the header, the processor byte and the section pointers.
pub(crate) fn read_header(bytes: &[u8]) -> Result<Header, HeaderFault> {
    if bytes.len() < 512 {
        return Err(HeaderFault::Truncated(format!(
            "{} bytes, shorter than the 512-byte header",
            bytes.len()
        )));
    }
    if bytes[1] != 0x50 {
        return Err(HeaderFault::NotC3d(format!(
            "header byte 2 is 0x{:02x}, a C3D file has 0x50",
            bytes[1]
        )));
    }
    let parameter_block = usize::from(bytes[0]);
    if parameter_block != 2 {
        // Files put it at block 2 in practice; another block is more likely a corrupt byte.
        return Err(HeaderFault::Corrupt(format!(
            "the header puts the parameter section at block {parameter_block}; genu reads files \
             with it at block 2"
        )));
    }
    let start = 512 * (parameter_block - 1);
    let Some(&processor_byte) = bytes.get(start + 3) else {
        return Err(HeaderFault::Truncated(format!(
            "{} bytes, the file ends before the parameter section (block {parameter_block})",
            bytes.len()
        )));
    };
    let processor = Processor::from_byte(processor_byte).ok_or_else(|| {
        HeaderFault::Corrupt(format!(
            "processor type byte is 0x{processor_byte:02x}; expected 0x54 (Intel), 0x55 (DEC) \
             or 0x56 (MIPS)"
        ))
    })?;
    let w = |i: usize| processor.u16([bytes[2 * i], bytes[2 * i + 1]]);
    let f = |i: usize| {
        processor.f32([
            bytes[2 * i],
            bytes[2 * i + 1],
            bytes[2 * i + 2],
            bytes[2 * i + 3],
        ])
    };
    let header = Header {
        processor,
        parameter_block,
        data_block: usize::from(w(8)),
        point_count: usize::from(w(1)),
        analog_per_frame: usize::from(w(2)),
        analog_per_channel: usize::from(w(9)),
        first_frame: usize::from(w(3)),
        last_frame: usize::from(w(4)),
        scale: f(6),
        rate_hz: f(10),
    };
    if header.data_block <= parameter_block {
        return Err(HeaderFault::Corrupt(format!(
            "the header puts the data section at block {}, not after the parameters (block {})",
            header.data_block, parameter_block
        )));
    }
    if header.data_offset() > bytes.len() {
        return Err(HeaderFault::Truncated(format!(
            "{} bytes, the file ends before the data section (block {}, byte {})",
            bytes.len(),
            header.data_block,
            header.data_offset()
        )));
    }
    Ok(header)
}

/// Values of one parameter.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Value {
    /// Characters (type −1).
    Chars(Vec<u8>),
    /// Bytes (type 1).
    Bytes(Vec<u8>),
    /// 16-bit integers (type 2).
    Ints(Vec<i16>),
    /// Floats (type 4).
    Floats(Vec<f32>),
}

/// One parameter: its dimensions (first varies fastest) and values.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Param {
    /// Dimensions as stored (empty for a scalar).
    pub dims: Vec<usize>,
    /// The values.
    pub value: Value,
    /// Byte offset of the values in the file.
    pub offset: usize,
}

/// The parameters of a file, by upper-case `(group, name)`.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Parameters {
    map: HashMap<(String, String), Param>,
    /// Where and why the walk stopped early, if it did.
    pub stopped: Option<String>,
}

impl Parameters {
    /// The parameter `group:name`.
    pub fn get(&self, group: &str, name: &str) -> Option<&Param> {
        self.map.get(&(group.to_string(), name.to_string()))
    }

    /// Integer values (floats are rounded, as some writers store counts as floats).
    pub fn ints(&self, group: &str, name: &str) -> Option<Vec<i64>> {
        match &self.get(group, name)?.value {
            Value::Ints(v) => Some(v.iter().map(|&x| i64::from(x)).collect()),
            Value::Bytes(v) => Some(v.iter().map(|&x| i64::from(x)).collect()),
            Value::Floats(v) => Some(v.iter().map(|&x| x.round() as i64).collect()),
            Value::Chars(_) => None,
        }
    }

    /// The first integer value.
    pub fn int(&self, group: &str, name: &str) -> Option<i64> {
        self.ints(group, name)?.first().copied()
    }

    /// Float values (integers converted).
    pub fn floats(&self, group: &str, name: &str) -> Option<Vec<f64>> {
        match &self.get(group, name)?.value {
            Value::Floats(v) => Some(v.iter().map(|&x| f64::from(x)).collect()),
            Value::Ints(v) => Some(v.iter().map(|&x| f64::from(x)).collect()),
            _ => None,
        }
    }

    /// A character array as strings: `dims[0]` characters each, trimmed of blanks and NULs.
    pub fn strings(&self, group: &str, name: &str) -> Option<Vec<String>> {
        let param = self.get(group, name)?;
        let Value::Chars(chars) = &param.value else {
            return None;
        };
        let width = param.dims.first().copied().unwrap_or(1).max(1);
        Some(
            chars
                .chunks(width)
                .map(|c| {
                    let s: String = c.iter().map(|&b| char::from(b)).collect();
                    s.trim_matches(|ch: char| ch.is_whitespace() || ch == '\0')
                        .to_string()
                })
                .collect(),
        )
    }

    /// `name`, then `name2`, `name3`, … concatenated (C3D splits lists longer than 255 entries).
    pub fn string_list(&self, group: &str, name: &str) -> Vec<String> {
        let mut all = self.strings(group, name).unwrap_or_default();
        for k in 2.. {
            match self.strings(group, &format!("{name}{k}")) {
                Some(more) => all.extend(more),
                None => break,
            }
        }
        all
    }

    /// One string (the whole character array).
    pub fn string(&self, group: &str, name: &str) -> Option<String> {
        let param = self.get(group, name)?;
        let Value::Chars(chars) = &param.value else {
            return None;
        };
        let s: String = chars.iter().map(|&b| char::from(b)).collect();
        Some(
            s.trim_matches(|ch: char| ch.is_whitespace() || ch == '\0')
                .to_string(),
        )
    }
}

/// Walks the parameter section. Never fails: a malformed record ends the walk, recorded in
/// [`Parameters::stopped`], keeping what was read before it.
pub(crate) fn read_parameters(bytes: &[u8], header: &Header) -> Parameters {
    let start = 512 * (header.parameter_block - 1);
    let end = header.data_offset().min(bytes.len());
    let section = bytes.get(start..end).unwrap_or_default();
    let p = header.processor;
    let mut groups: HashMap<u8, String> = HashMap::new();
    let mut records: Vec<(u8, String, Param)> = Vec::new();
    let mut stopped = None;
    let mut i = 4;
    while let Some(&[name_len, id]) = section
        .get(i..i + 2)
        .and_then(|s| <&[u8; 2]>::try_from(s).ok())
    {
        let id = id as i8;
        let n = usize::from((name_len as i8).unsigned_abs());
        if n == 0 || id == 0 {
            break; // end of the section
        }
        let j = i + 2 + n;
        let (Some(name), Some(&[o0, o1])) = (
            section.get(i + 2..j),
            section
                .get(j..j + 2)
                .and_then(|s| <&[u8; 2]>::try_from(s).ok()),
        ) else {
            stopped = Some(format!(
                "record at parameter byte {i} runs past the section"
            ));
            break;
        };
        let name = String::from_utf8_lossy(name).to_ascii_uppercase();
        let offset = usize::from(p.u16([o0, o1]));
        if id < 0 {
            groups.insert(id.unsigned_abs(), name);
        } else {
            match read_value(section, j + 2, p, start) {
                Some(param) => records.push((id.unsigned_abs(), name, param)),
                None => {
                    stopped = Some(format!(
                        "parameter {name} at byte {i} runs past the section"
                    ));
                    break;
                }
            }
        }
        if offset == 0 {
            break; // last record
        }
        i = j + offset;
    }
    let mut map = HashMap::new();
    for (group_id, name, param) in records {
        let group = groups
            .get(&group_id)
            .cloned()
            .unwrap_or_else(|| group_id.to_string());
        map.insert((group, name), param);
    }
    Parameters { map, stopped }
}

/// Type, dimensions and data of a parameter record starting at `k` of a section that starts at
/// byte `base` of the file.
fn read_value(section: &[u8], k: usize, p: Processor, base: usize) -> Option<Param> {
    let kind = *section.get(k)? as i8;
    let ndims = usize::from(*section.get(k + 1)?);
    let dims: Vec<usize> = section
        .get(k + 2..k + 2 + ndims)?
        .iter()
        .map(|&d| usize::from(d))
        .collect();
    // 1 for a scalar (no dimensions); seven dimensions of 255 overflow a 32-bit usize.
    let count = dims.iter().try_fold(1usize, |n, &d| n.checked_mul(d))?;
    let size = usize::from(kind.unsigned_abs()).checked_mul(count)?;
    let data = section.get(k + 2 + ndims..(k + 2 + ndims).checked_add(size)?)?;
    let value = match kind {
        -1 => Value::Chars(data.to_vec()),
        1 => Value::Bytes(data.to_vec()),
        2 => Value::Ints(data.chunks_exact(2).map(|b| p.i16([b[0], b[1]])).collect()),
        4 => Value::Floats(
            data.chunks_exact(4)
                .map(|b| p.f32([b[0], b[1], b[2], b[3]]))
                .collect(),
        ),
        _ => return None,
    };
    Some(Param {
        dims,
        value,
        offset: base + k + 2 + ndims,
    })
}

/// For each point sample (frame-major, `frames` × `header.point_count`), whether its fourth word
/// (cameras and residual) is negative, which the C3D format uses to mark an invalid sample.
///
/// A float word is compared as a float, not narrowed to `i16` first: files that store the two
/// raw 16-bit words in the float (e.g. `0x7f007f00`, about 1.7e38) would all read as invalid.
pub(crate) fn invalid_points(bytes: &[u8], header: &Header, frames: usize) -> Vec<bool> {
    let per_frame = header.bytes_per_frame();
    let (size, word) = if header.is_float() { (16, 12) } else { (8, 6) };
    let p = header.processor;
    let mut invalid = Vec::with_capacity(frames * header.point_count);
    for f in 0..frames {
        for m in 0..header.point_count {
            let at = header.data_offset() + f * per_frame + m * size + word;
            let negative = if header.is_float() {
                bytes
                    .get(at..at + 4)
                    .map(|b| p.f32([b[0], b[1], b[2], b[3]]) < 0.0)
            } else {
                bytes.get(at..at + 2).map(|b| p.i16([b[0], b[1]]) < 0)
            };
            invalid.push(negative.unwrap_or(true));
        }
    }
    invalid
}

/// The numbers of the data section, decoded but not yet scaled to units.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct DataSection {
    /// Point coordinates, frame-major (`frames` × `header.point_count`), in POINT:UNITS: floats
    /// as stored, 16-bit integers times the header's |scale| (in f32).
    pub points: Vec<[f32; 3]>,
    /// Analog words per channel (`channels` × `frames · header.analog_per_channel`), as stored:
    /// floats, or 16-bit integers read as signed, or as unsigned when `unsigned` (ANALOG:FORMAT
    /// `UNSIGNED`); offset and scales are applied by the caller.
    pub analog: Vec<Vec<f32>>,
}

/// Decodes `frames` frames of the data section with `channels` analog channels, or `None` when
/// the file ends first. Frame `f` holds its points (x, y, z, then the cameras/residual word), then
/// `analog_per_channel` rounds of one word per channel. Only what the file holds is allocated:
/// the caller has checked `frames` against the file's length.
pub(crate) fn read_data(
    bytes: &[u8],
    header: &Header,
    frames: usize,
    channels: usize,
    unsigned: bool,
) -> Option<DataSection> {
    let p = header.processor;
    let float = header.is_float();
    let word = if float { 4 } else { 2 };
    let point_bytes = 4 * word;
    let per_frame = header.bytes_per_frame();
    let section = bytes.get(header.data_offset()..)?;
    let section = section.get(..frames.checked_mul(per_frame)?)?;
    let scale = header.scale.abs();
    let value = |at: &[u8]| -> f32 {
        match (float, unsigned) {
            (true, _) => p.f32([at[0], at[1], at[2], at[3]]),
            (false, false) => f32::from(p.i16([at[0], at[1]])),
            (false, true) => f32::from(p.u16([at[0], at[1]])),
        }
    };
    let count = header.point_count;
    let mut points = Vec::with_capacity(frames * count);
    let per_channel = header.analog_per_channel;
    let mut analog = vec![Vec::with_capacity(frames * per_channel); channels];
    if per_frame == 0 {
        return Some(DataSection { points, analog });
    }
    for frame in section.chunks_exact(per_frame) {
        let (point_words, analog_words) = frame.split_at(count * point_bytes);
        for point in point_words.chunks_exact(point_bytes) {
            let xyz = [0, 1, 2].map(|axis| {
                let at = &point[axis * word..];
                if float {
                    p.f32([at[0], at[1], at[2], at[3]])
                } else {
                    f32::from(p.i16([at[0], at[1]])) * scale
                }
            });
            points.push(xyz);
        }
        if channels > 0 {
            let round = channels * word;
            for sample in analog_words.chunks_exact(round).take(per_channel) {
                for (channel, at) in analog.iter_mut().zip(sample.chunks_exact(word)) {
                    channel.push(value(at));
                }
            }
        }
    }
    Some(DataSection { points, analog })
}

/// Events stored in the header (up to 18): `(label, time in s)`, for files whose parameters have
/// no EVENT group.
pub(crate) fn header_events(bytes: &[u8], header: &Header) -> Vec<(String, f64)> {
    let p = header.processor;
    let word = |i: usize| p.i16([bytes[2 * i], bytes[2 * i + 1]]);
    if word(149) != 12345 {
        return Vec::new(); // the header holds no event labels or times
    }
    let count = usize::try_from(word(150)).unwrap_or(0).min(18);
    (0..count)
        .map(|i| {
            let t = &bytes[304 + 4 * i..308 + 4 * i];
            let label: String = bytes[396 + 4 * i..400 + 4 * i]
                .iter()
                .map(|&b| char::from(b))
                .collect();
            (
                label
                    .trim_matches(|c: char| c.is_whitespace() || c == '\0')
                    .to_string(),
                f64::from(p.f32([t[0], t[1], t[2], t[3]])),
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dec_floats_are_a_quarter_of_the_word_swapped_ieee_value() {
        // 1.0 in DEC F-floating is 0x4080 0x0000 (exponent 129, mantissa 0.5).
        assert!((Processor::Dec.f32([0x80, 0x40, 0x00, 0x00]) - 1.0).abs() < 1e-7);
        // −50.0: the bits of IEEE −200.0 (0xC3480000), words swapped.
        assert!((Processor::Dec.f32([0x48, 0xC3, 0x00, 0x00]) + 50.0).abs() < 1e-5);
        assert!(Processor::Dec.f32([0, 0, 0, 0]).abs() < 1e-30);
        assert!((Processor::Mips.f32(1.5f32.to_be_bytes()) - 1.5).abs() < 1e-7);
    }

    /// A minimal Intel file: header, one parameter block, an empty data section.
    fn tiny() -> Vec<u8> {
        let mut b = vec![0u8; 1024];
        b[0] = 2;
        b[1] = 0x50;
        b[16..18].copy_from_slice(&3u16.to_le_bytes()); // data at block 3
        b[20..24].copy_from_slice(&100f32.to_le_bytes());
        b[12..16].copy_from_slice(&(-1f32).to_le_bytes());
        let s = 512;
        b[s + 2] = 1;
        b[s + 3] = 0x54;
        let mut rec: Vec<u8> = vec![5, 0xFF]; // group 1 "POINT"
        rec.extend(b"POINT");
        rec.extend(3u16.to_le_bytes());
        rec.push(0); // empty description
        // parameter "RATE" in group 1: float scalar
        rec.extend([4, 1]);
        rec.extend(b"RATE");
        rec.extend(0u16.to_le_bytes()); // last record
        rec.extend([4, 0]); // float, no dimensions
        rec.extend(100f32.to_le_bytes());
        rec.push(0);
        b[s + 4..s + 4 + rec.len()].copy_from_slice(&rec);
        b
    }

    #[test]
    fn reads_a_minimal_header_and_parameter() {
        let b = tiny();
        let h = read_header(&b).unwrap();
        assert_eq!(h.processor, Processor::Intel);
        assert!(h.is_float());
        assert_eq!(h.data_offset(), 1024);
        let p = read_parameters(&b, &h);
        assert_eq!(p.floats("POINT", "RATE"), Some(vec![100.0]));
        assert_eq!(p.stopped, None);
    }

    #[test]
    fn header_faults_are_classified() {
        assert!(matches!(
            read_header(&[0u8; 100]),
            Err(HeaderFault::Truncated(_))
        ));
        let mut b = tiny();
        b[1] = 0x51;
        assert!(matches!(read_header(&b), Err(HeaderFault::NotC3d(_))));
        let mut b = tiny();
        b[512 + 3] = 0x99;
        assert!(matches!(read_header(&b), Err(HeaderFault::Corrupt(m)) if m.contains("0x99")));
        let mut b = tiny();
        b[16] = 9;
        assert!(matches!(read_header(&b), Err(HeaderFault::Truncated(m)) if m.contains("block 9")));
    }

    #[test]
    fn a_record_running_past_the_section_stops_the_walk() {
        let mut b = tiny();
        let k = 512 + 4 + 11 + 8; // the RATE record's dimension count
        b[k] = 3;
        b[k + 1] = 200;
        b[k + 2] = 200;
        b[k + 3] = 200;
        let h = read_header(&b).unwrap();
        let p = read_parameters(&b, &h);
        assert!(p.get("POINT", "RATE").is_none());
        assert!(p.stopped.unwrap().contains("RATE"));
    }
}

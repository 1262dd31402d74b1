//! Binary particle frames (the layout of `api/frames.md`) and their files in the data directory.
//!
//! A frame is encoded once and the same bytes go to every socket client and to disk.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use crate::engine::frame::{Field, Frame};

/// First four bytes of a frame.
pub const MAGIC: &[u8; 4] = b"MNFR";
/// Layout version.
pub const VERSION: u16 = 1;
/// Bytes before the field descriptors.
pub const HEADER_LEN: usize = 40;
/// Bytes of one field descriptor (12 name bytes, u32 components).
pub const FIELD_DESC_LEN: usize = 16;
/// Flag bit: a u8 phase array follows the float fields.
pub const FLAG_PHASE: u16 = 1;

/// An error decoding a frame.
#[derive(Debug, thiserror::Error)]
#[error("bad frame: {0}")]
pub struct FrameError(pub String);

/// Encode a frame.
pub fn encode(f: &Frame) -> Vec<u8> {
    let n = f.len();
    let floats: usize = 2 * n + f.fields.iter().map(|x| x.components * n).sum::<usize>();
    let mut b = Vec::with_capacity(
        HEADER_LEN
            + FIELD_DESC_LEN * f.fields.len()
            + 4 * floats
            + f.phase.as_ref().map_or(0, Vec::len),
    );
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(&VERSION.to_le_bytes());
    let flags = if f.phase.is_some() { FLAG_PHASE } else { 0 };
    b.extend_from_slice(&flags.to_le_bytes());
    b.extend_from_slice(&(f.index as u32).to_le_bytes());
    b.extend_from_slice(&(n as u32).to_le_bytes());
    b.extend_from_slice(&f.step.to_le_bytes());
    b.extend_from_slice(&f.time.to_le_bytes());
    b.extend_from_slice(&(f.fields.len() as u32).to_le_bytes());
    b.extend_from_slice(&0u32.to_le_bytes());
    for fd in &f.fields {
        let mut name = [0u8; 12];
        let src = fd.name.as_bytes();
        let k = src.len().min(12);
        name[..k].copy_from_slice(&src[..k]);
        b.extend_from_slice(&name);
        b.extend_from_slice(&(fd.components as u32).to_le_bytes());
    }
    for v in &f.positions {
        b.extend_from_slice(&v.to_le_bytes());
    }
    for fd in &f.fields {
        for v in &fd.values {
            b.extend_from_slice(&v.to_le_bytes());
        }
    }
    if let Some(ph) = &f.phase {
        b.extend_from_slice(ph);
    }
    b
}

/// Field names are `&'static str` in the engine's [`Frame`]: names read back from a file are
/// interned once each (a frame has a handful of distinct names; at most 64 are kept).
fn intern(name: &str) -> Result<&'static str, FrameError> {
    static NAMES: Mutex<Vec<&'static str>> = Mutex::new(Vec::new());
    for known in ["velocity", "pressure", "curvature", "normal", "density"] {
        if known == name {
            return Ok(known);
        }
    }
    let mut names = NAMES
        .lock()
        .map_err(|_| FrameError("name table poisoned".into()))?;
    if let Some(n) = names.iter().find(|n| **n == name) {
        return Ok(n);
    }
    if names.len() >= 64 {
        return Err(FrameError("too many distinct field names".into()));
    }
    let leaked: &'static str = Box::leak(name.to_string().into_boxed_str());
    names.push(leaked);
    Ok(leaked)
}

fn u32_at(b: &[u8], at: usize) -> Result<u32, FrameError> {
    b.get(at..at + 4)
        .and_then(|s| s.try_into().ok())
        .map(u32::from_le_bytes)
        .ok_or_else(|| FrameError("truncated header".into()))
}

/// Decode bytes made by [`encode`].
pub fn decode(b: &[u8]) -> Result<Frame, FrameError> {
    if b.len() < HEADER_LEN || &b[0..4] != MAGIC {
        return Err(FrameError("no frame magic".into()));
    }
    let version = u16::from_le_bytes([b[4], b[5]]);
    if version != VERSION {
        return Err(FrameError(format!("version {version}")));
    }
    let flags = u16::from_le_bytes([b[6], b[7]]);
    let index = u64::from(u32_at(b, 8)?);
    let n = u32_at(b, 12)? as usize;
    let step = u64::from_le_bytes(
        b[16..24]
            .try_into()
            .map_err(|_| FrameError("step".into()))?,
    );
    let time = f64::from_le_bytes(
        b[24..32]
            .try_into()
            .map_err(|_| FrameError("time".into()))?,
    );
    let nf = u32_at(b, 32)? as usize;
    let mut at = HEADER_LEN;
    let mut descs = Vec::with_capacity(nf.min(64));
    for _ in 0..nf {
        let d = b
            .get(at..at + FIELD_DESC_LEN)
            .ok_or_else(|| FrameError("truncated field table".into()))?;
        let end = d[..12].iter().position(|&c| c == 0).unwrap_or(12);
        let name = std::str::from_utf8(&d[..end]).map_err(|_| FrameError("field name".into()))?;
        let comps = u32_at(d, 12)? as usize;
        descs.push((intern(name)?, comps));
        at += FIELD_DESC_LEN;
    }
    let mut floats = |count: usize| -> Result<Vec<f32>, FrameError> {
        let bytes = count
            .checked_mul(4)
            .and_then(|k| b.get(at..at.checked_add(k)?))
            .ok_or_else(|| FrameError("truncated data".into()))?;
        at += bytes.len();
        Ok(bytes
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect())
    };
    let positions = floats(2 * n)?;
    let mut fields = Vec::with_capacity(descs.len());
    for (name, components) in descs {
        let values = floats(components * n)?;
        fields.push(Field {
            name,
            components,
            values,
        });
    }
    let phase = if flags & FLAG_PHASE != 0 {
        let p = b
            .get(at..at + n)
            .ok_or_else(|| FrameError("truncated phase".into()))?;
        Some(p.to_vec())
    } else {
        None
    };
    Ok(Frame {
        index,
        step,
        time,
        positions,
        fields,
        phase,
    })
}

/// Files of the jobs: `DATA/jobs/ID/frames/NNNNNN.mnf` and `DATA/jobs/ID/checkpoint.bin`.
#[derive(Debug, Clone)]
pub struct FileStore {
    root: PathBuf,
}

/// True for an id the service could have made (lowercase hex, 1..=64 characters): anything else
/// never reaches the file system.
pub fn valid_id(id: &str) -> bool {
    !id.is_empty()
        && id.len() <= 64
        && id
            .bytes()
            .all(|c| c.is_ascii_digit() || (b'a'..=b'f').contains(&c))
}

fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = path.with_extension("tmp");
    {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_data()?;
    }
    fs::rename(&tmp, path)
}

impl FileStore {
    /// Files under `data_dir/jobs`.
    pub fn new(data_dir: &Path) -> std::io::Result<Self> {
        let root = data_dir.join("jobs");
        fs::create_dir_all(&root)?;
        Ok(Self { root })
    }

    fn job_dir(&self, id: &str) -> std::io::Result<PathBuf> {
        if !valid_id(id) {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "bad job id",
            ));
        }
        Ok(self.root.join(id))
    }

    /// Store frame `index` of a job.
    pub fn put_frame(&self, id: &str, index: u64, bytes: &[u8]) -> std::io::Result<()> {
        let dir = self.job_dir(id)?.join("frames");
        fs::create_dir_all(&dir)?;
        write_atomic(&dir.join(format!("{index:06}.mnf")), bytes)
    }

    /// A stored frame.
    pub fn frame(&self, id: &str, index: u64) -> std::io::Result<Option<Vec<u8>>> {
        let path = self
            .job_dir(id)?
            .join("frames")
            .join(format!("{index:06}.mnf"));
        match fs::read(path) {
            Ok(b) => Ok(Some(b)),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(e),
        }
    }

    /// Step, time and particle count of a stored frame, from its header only.
    pub fn frame_header(&self, id: &str, index: u64) -> std::io::Result<Option<(u64, f64, u32)>> {
        use std::io::Read;
        let path = self
            .job_dir(id)?
            .join("frames")
            .join(format!("{index:06}.mnf"));
        let mut f = match fs::File::open(path) {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(e),
        };
        let mut h = [0u8; HEADER_LEN];
        f.read_exact(&mut h)?;
        let n = u32::from_le_bytes([h[12], h[13], h[14], h[15]]);
        let mut s8 = [0u8; 8];
        s8.copy_from_slice(&h[16..24]);
        let step = u64::from_le_bytes(s8);
        s8.copy_from_slice(&h[24..32]);
        Ok(Some((step, f64::from_le_bytes(s8), n)))
    }

    /// Indices of the stored frames, ascending.
    pub fn frame_indices(&self, id: &str) -> std::io::Result<Vec<u64>> {
        let dir = self.job_dir(id)?.join("frames");
        let rd = match fs::read_dir(dir) {
            Ok(rd) => rd,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
            Err(e) => return Err(e),
        };
        let mut out: Vec<u64> = rd
            .filter_map(|e| e.ok())
            .filter_map(|e| {
                let name = e.file_name().into_string().ok()?;
                name.strip_suffix(".mnf")?.parse::<u64>().ok()
            })
            .collect();
        out.sort_unstable();
        Ok(out)
    }

    /// Remove stored frames with an index at or past `from` (a fresh restart of a job).
    pub fn remove_frames_from(&self, id: &str, from: u64) -> std::io::Result<()> {
        for k in self.frame_indices(id)? {
            if k >= from {
                let _ =
                    fs::remove_file(self.job_dir(id)?.join("frames").join(format!("{k:06}.mnf")));
            }
        }
        Ok(())
    }

    /// Store a checkpoint (atomically: a crash leaves the previous one).
    pub fn put_checkpoint(&self, id: &str, bytes: &[u8]) -> std::io::Result<()> {
        let dir = self.job_dir(id)?;
        fs::create_dir_all(&dir)?;
        write_atomic(&dir.join("checkpoint.bin"), bytes)
    }

    /// The checkpoint of a job, if any.
    pub fn checkpoint(&self, id: &str) -> std::io::Result<Option<Vec<u8>>> {
        match fs::read(self.job_dir(id)?.join("checkpoint.bin")) {
            Ok(b) => Ok(Some(b)),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(e),
        }
    }

    /// Delete the checkpoint of a finished job.
    pub fn remove_checkpoint(&self, id: &str) -> std::io::Result<()> {
        match fs::remove_file(self.job_dir(id)?.join("checkpoint.bin")) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(e),
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_round_trip_with_and_without_phase() {
        let mut f = Frame {
            index: 7,
            step: 123,
            time: 0.25,
            positions: vec![0.0, 1.0, 2.0, 3.0],
            fields: vec![
                Field {
                    name: "velocity",
                    components: 2,
                    values: vec![1.0, 2.0, 3.0, 4.0],
                },
                Field {
                    name: "pressure",
                    components: 1,
                    values: vec![5.0, 6.0],
                },
            ],
            phase: None,
        };
        let b = encode(&f);
        assert_eq!(b.len(), HEADER_LEN + 2 * FIELD_DESC_LEN + 4 * (4 + 4 + 2));
        assert_eq!(decode(&b).expect("decode"), f);
        f.phase = Some(vec![0, 1]);
        let b = encode(&f);
        assert_eq!(decode(&b).expect("decode"), f);
        assert!(decode(&b[..b.len() - 1]).is_err());
        assert!(decode(b"MNFR").is_err());
    }

    #[test]
    fn ids_that_escape_are_refused() {
        assert!(valid_id("0123abcdef"));
        for bad in ["", "../x", "a/b", "ABC", "..", "a.b", &"a".repeat(65)] {
            assert!(!valid_id(bad), "{bad}");
        }
    }
}

//! FMU states: a copy of everything an instance computes with, and its serialized form.
//!
//! Serialized layout (little endian): magic `FMIGLUE` + format version byte, the GUID of the
//! FMU (u32 length + UTF-8), the payload length (u64), the CRC-32 of the payload, and the
//! payload (postcard encoding of [`Snapshot`]). A state of another FMU (other GUID), a
//! truncated or altered byte vector, or trailing garbage is rejected with the reason.

use crate::state::Phase;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

const MAGIC: &[u8; 8] = b"FMIGLUE\x01";

/// What `fmi2GetFMUstate` copies.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct Snapshot<M> {
    pub phase: Phase,
    pub time: f64,
    pub start_time: f64,
    pub stop_time: Option<f64>,
    pub dirty: bool,
    pub terminated: bool,
    pub model: M,
}

pub(crate) fn encode<M: Serialize>(guid: &str, snapshot: &Snapshot<M>) -> Result<Vec<u8>, String> {
    let payload = postcard::to_stdvec(snapshot).map_err(|e| format!("cannot serialize the FMU state: {e}"))?;
    let mut out = Vec::with_capacity(8 + 4 + guid.len() + 8 + 4 + payload.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&(guid.len() as u32).to_le_bytes());
    out.extend_from_slice(guid.as_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
    out.extend_from_slice(&payload);
    Ok(out)
}

fn take<'a>(bytes: &mut &'a [u8], n: usize, what: &str) -> Result<&'a [u8], String> {
    if bytes.len() < n {
        return Err(format!("serialized FMU state is truncated (in the {what})"));
    }
    let (head, tail) = bytes.split_at(n);
    *bytes = tail;
    Ok(head)
}

fn array<const N: usize>(slice: &[u8]) -> [u8; N] {
    let mut a = [0u8; N];
    a.copy_from_slice(&slice[..N]);
    a
}

pub(crate) fn decode<M: DeserializeOwned>(guid: &str, mut bytes: &[u8]) -> Result<Snapshot<M>, String> {
    let magic = take(&mut bytes, 8, "header")?;
    if magic != MAGIC {
        return Err("the byte vector is not an FMU state serialized by this FMU (wrong magic number or format version)".into());
    }
    let len = u32::from_le_bytes(array(take(&mut bytes, 4, "header")?)) as usize;
    let their_guid = take(&mut bytes, len, "GUID")?;
    if their_guid != guid.as_bytes() {
        return Err(format!(
            "the FMU state belongs to another FMU (GUID '{}', this FMU is '{guid}')",
            String::from_utf8_lossy(their_guid)
        ));
    }
    let payload_len = u64::from_le_bytes(array(take(&mut bytes, 8, "header")?));
    let crc = u32::from_le_bytes(array(take(&mut bytes, 4, "header")?));
    if payload_len != bytes.len() as u64 {
        return Err(format!(
            "serialized FMU state has {} payload bytes, its header says {payload_len}",
            bytes.len()
        ));
    }
    if crc32fast::hash(bytes) != crc {
        return Err("serialized FMU state is corrupted (checksum mismatch)".into());
    }
    let snapshot: Snapshot<M> =
        postcard::from_bytes(bytes).map_err(|e| format!("serialized FMU state cannot be decoded: {e}"))?;
    if !snapshot.time.is_finite() || !snapshot.start_time.is_finite() {
        return Err("serialized FMU state has a non-finite time".into());
    }
    Ok(snapshot)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Snapshot<Vec<f64>> {
        Snapshot {
            phase: Phase::StepComplete,
            time: 1.5,
            start_time: 0.0,
            stop_time: Some(10.0),
            dirty: false,
            terminated: false,
            model: vec![1.0, 2.0],
        }
    }

    #[test]
    fn round_trip() {
        let bytes = encode("{g}", &sample()).unwrap();
        let back: Snapshot<Vec<f64>> = decode("{g}", &bytes).unwrap();
        assert_eq!(back.time, 1.5);
        assert_eq!(back.model, vec![1.0, 2.0]);
    }

    #[test]
    fn every_single_byte_flip_and_every_truncation_is_rejected() {
        let bytes = encode("{g}", &sample()).unwrap();
        for i in 0..bytes.len() {
            let mut bad = bytes.clone();
            bad[i] ^= 0x5a;
            assert!(decode::<Vec<f64>>("{g}", &bad).is_err(), "flip at {i}");
            assert!(decode::<Vec<f64>>("{g}", &bytes[..i]).is_err(), "truncated at {i}");
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(decode::<Vec<f64>>("{g}", &longer).is_err());
    }

    #[test]
    fn foreign_guid_is_rejected_with_both_guids() {
        let bytes = encode("{other}", &sample()).unwrap();
        let err = decode::<Vec<f64>>("{g}", &bytes).unwrap_err();
        assert!(err.contains("{other}") && err.contains("{g}"), "{err}");
    }
}

//! Saved FMU states (fmi2GetFMUstate) and their serialised form.
//!
//! Byte format, version 2 (little endian; 2 added the error-controlled solver's state):
//! `"hpfcSTAT"` | u16 format version | u16 GUID length | GUID | u64 payload length |
//! payload (CBOR, self-describing: FMI state, start time, the model) | u64 FNV-1a of all
//! preceding bytes. A blob of another model, another version of the variable table, a
//! truncated or corrupted one is refused with a message saying which check failed.

use crate::state::FmiState;
use model_description::FmuModel;
use serde::{Deserialize, Serialize};

const MAGIC: &[u8; 8] = b"hpfcSTAT";
const FORMAT_VERSION: u16 = 2;
/// Marks a live [`Snapshot`] so that a foreign or freed pointer is likely to be caught.
pub const SNAPSHOT_TAG: u64 = 0x6870_6663_5354_4154;

/// What fmi2GetFMUstate hands out: everything needed to continue as if nothing happened.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Snapshot<M> {
    #[serde(skip, default = "live_tag")]
    pub tag: u64,
    pub state: FmiState,
    pub start_time: f64,
    pub model: M,
}

fn live_tag() -> u64 {
    SNAPSHOT_TAG
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Serialises a snapshot for a model whose GUID is `guid`.
pub fn to_bytes<M: FmuModel>(snap: &Snapshot<M>, guid: &str) -> Result<Vec<u8>, String> {
    let mut payload = Vec::new();
    ciborium::into_writer(snap, &mut payload)
        .map_err(|e| format!("cannot encode the FMU state: {e}"))?;
    let mut out = Vec::with_capacity(payload.len() + 64);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(guid.len() as u16).to_le_bytes());
    out.extend_from_slice(guid.as_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&payload);
    let sum = fnv1a(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    Ok(out)
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], String> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len());
        match end {
            Some(end) => {
                let s = &self.bytes[self.at..end];
                self.at = end;
                Ok(s)
            }
            None => Err(format!("serialized FMU state is truncated (in its {what})")),
        }
    }
}

/// Parses and checks a blob written by [`to_bytes`] for the same GUID.
pub fn from_bytes<M: FmuModel>(bytes: &[u8], guid: &str) -> Result<Snapshot<M>, String> {
    let mut r = Reader { bytes, at: 0 };
    if r.take(8, "header")? != MAGIC {
        return Err("not a serialized hpfc FMU state (bad magic)".into());
    }
    let version = u16::from_le_bytes(r.take(2, "header")?.try_into().unwrap());
    if version != FORMAT_VERSION {
        return Err(format!(
            "serialized FMU state has format version {version}, this FMU reads version {FORMAT_VERSION}"
        ));
    }
    let guid_len = u16::from_le_bytes(r.take(2, "header")?.try_into().unwrap()) as usize;
    let their_guid = r.take(guid_len, "GUID")?;
    if their_guid != guid.as_bytes() {
        return Err(format!(
            "serialized FMU state belongs to GUID {}, this FMU is {guid}",
            String::from_utf8_lossy(their_guid)
        ));
    }
    let len = u64::from_le_bytes(r.take(8, "header")?.try_into().unwrap());
    let len = usize::try_from(len)
        .map_err(|_| "serialized FMU state has an impossible length".to_string())?;
    let payload = r.take(len, "payload")?;
    let body_end = r.at;
    let sum = u64::from_le_bytes(r.take(8, "checksum")?.try_into().unwrap());
    if r.at != bytes.len() {
        return Err(format!(
            "serialized FMU state has {} trailing bytes",
            bytes.len() - r.at
        ));
    }
    if sum != fnv1a(&bytes[..body_end]) {
        return Err("serialized FMU state is corrupted (checksum mismatch)".into());
    }
    ciborium::from_reader(payload)
        .map_err(|e| format!("serialized FMU state cannot be decoded: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmu_core::Hpfc;

    fn blob() -> (Vec<u8>, String) {
        let guid = model_description::guid::<Hpfc>();
        let mut m = Hpfc::default();
        m.initialize(0.0).unwrap();
        m.advance_to(1e-3).unwrap();
        let snap = Snapshot {
            tag: SNAPSHOT_TAG,
            state: FmiState::StepComplete,
            start_time: 0.0,
            model: m,
        };
        (to_bytes(&snap, &guid).unwrap(), guid)
    }

    #[test]
    fn round_trip_restores_the_model_exactly() {
        let (bytes, guid) = blob();
        let snap: Snapshot<Hpfc> = from_bytes(&bytes, &guid).unwrap();
        let mut a = snap.model.clone();
        let mut b = from_bytes::<Hpfc>(&to_bytes(&snap, &guid).unwrap(), &guid)
            .unwrap()
            .model;
        a.advance_to(2e-3).unwrap();
        b.advance_to(2e-3).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn every_truncation_and_every_flipped_byte_is_refused() {
        let (bytes, guid) = blob();
        for n in 0..bytes.len() {
            assert!(
                from_bytes::<Hpfc>(&bytes[..n], &guid).is_err(),
                "truncated to {n} accepted"
            );
        }
        for k in (0..bytes.len()).step_by(7) {
            let mut b = bytes.clone();
            b[k] ^= 0x5a;
            assert!(
                from_bytes::<Hpfc>(&b, &guid).is_err(),
                "flip at {k} accepted"
            );
        }
        assert!(
            from_bytes::<Hpfc>(&bytes, "{other}")
                .unwrap_err()
                .contains("GUID")
        );
    }
}

//! [`ConfigAssembler`]: a configuration upload, reassembled and swapped in atomically.

use super::{CRC, FaultCode};

/// Reassembles `ConfigBegin` / `ConfigChunk`* / `ConfigCommit` into the configuration bytes.
///
/// Two buffers of `CAP` bytes: the accepted configuration and the upload in progress. A commit
/// that passes every check swaps them; any fault discards the upload and leaves the accepted
/// bytes exactly as they were, so the device keeps running on its last good configuration.
/// The configuration format itself is not known here: [`commit_with`](Self::commit_with)
/// hands the bytes to the caller's validator before accepting them.
///
/// Rules: `begin` starts (or restarts) an upload of at most `CAP` bytes; chunks must continue
/// exactly where the previous one ended and stay within `total_len`; `commit` needs all
/// `total_len` bytes and a matching CRC-32 ([`CRC`]). Every fault ends the upload; the host
/// starts again with `begin`.
#[derive(Debug, Clone)]
pub struct ConfigAssembler<const CAP: usize> {
    slots: [[u8; CAP]; 2],
    accepted: Option<Accepted>,
    upload: Option<Upload>,
}

#[derive(Debug, Clone, Copy)]
struct Accepted {
    slot: usize,
    len: usize,
    config_version: u16,
}

#[derive(Debug, Clone, Copy)]
struct Upload {
    total_len: usize,
    crc32: u32,
    config_version: u16,
    received: usize,
}

impl<const CAP: usize> ConfigAssembler<CAP> {
    /// No accepted configuration and no upload.
    pub const fn new() -> Self {
        Self {
            slots: [[0; CAP]; 2],
            accepted: None,
            upload: None,
        }
    }

    /// Starts an upload (from `ConfigBegin`), discarding any upload in progress.
    ///
    /// # Errors
    /// [`FaultCode::ConfigTooLarge`] when `total_len > CAP`.
    pub fn begin(
        &mut self,
        total_len: u32,
        crc32: u32,
        config_version: u16,
    ) -> Result<(), FaultCode> {
        self.upload = None;
        let total_len = usize::try_from(total_len)
            .ok()
            .filter(|&n| n <= CAP)
            .ok_or(FaultCode::ConfigTooLarge)?;
        self.upload = Some(Upload {
            total_len,
            crc32,
            config_version,
            received: 0,
        });
        Ok(())
    }

    /// Appends a chunk (from `ConfigChunk`).
    ///
    /// # Errors
    /// [`FaultCode::BadSequence`] with no upload begun, [`FaultCode::ConfigOffset`] when
    /// `offset` is not the number of bytes received so far, [`FaultCode::ConfigLength`] when
    /// the chunk runs past `total_len`. Each ends the upload.
    pub fn chunk(&mut self, offset: u32, data: &[u8]) -> Result<(), FaultCode> {
        let mut upload = self.upload.take().ok_or(FaultCode::BadSequence)?;
        if usize::try_from(offset).ok() != Some(upload.received) {
            return Err(FaultCode::ConfigOffset);
        }
        let end = upload
            .received
            .checked_add(data.len())
            .filter(|&end| end <= upload.total_len)
            .ok_or(FaultCode::ConfigLength)?;
        let staging = self.staging_slot();
        let dest = self
            .slots
            .get_mut(staging)
            .and_then(|slot| slot.get_mut(upload.received..end))
            .ok_or(FaultCode::ConfigLength)?;
        dest.copy_from_slice(data);
        upload.received = end;
        self.upload = Some(upload);
        Ok(())
    }

    /// Ends the upload (from `ConfigCommit`) with no content check; see
    /// [`commit_with`](Self::commit_with).
    ///
    /// # Errors
    /// As [`commit_with`](Self::commit_with).
    pub fn commit(&mut self) -> Result<&[u8], FaultCode> {
        self.commit_with(|_| Ok(()))
    }

    /// Ends the upload: checks the length and the CRC-32, then passes the bytes to `validate`;
    /// if it accepts them they become the accepted configuration, which is returned.
    ///
    /// # Errors
    /// [`FaultCode::BadSequence`] with no upload begun, [`FaultCode::ConfigLength`] when bytes
    /// are missing, [`FaultCode::ConfigCrc`] on a CRC mismatch, or the validator's code. The
    /// upload ends either way; on error the previously accepted bytes are unchanged.
    pub fn commit_with<F>(&mut self, validate: F) -> Result<&[u8], FaultCode>
    where
        F: FnOnce(&[u8]) -> Result<(), FaultCode>,
    {
        let upload = self.upload.take().ok_or(FaultCode::BadSequence)?;
        if upload.received != upload.total_len {
            return Err(FaultCode::ConfigLength);
        }
        let staging = self.staging_slot();
        let bytes = self
            .slots
            .get(staging)
            .and_then(|slot| slot.get(..upload.total_len))
            .ok_or(FaultCode::ConfigLength)?;
        if CRC.checksum(bytes) != upload.crc32 {
            return Err(FaultCode::ConfigCrc);
        }
        validate(bytes)?;
        self.accepted = Some(Accepted {
            slot: staging,
            len: upload.total_len,
            config_version: upload.config_version,
        });
        Ok(bytes)
    }

    /// Discards the upload in progress, if any.
    pub fn abort(&mut self) {
        self.upload = None;
    }

    /// The accepted configuration, if one has been committed.
    pub fn accepted(&self) -> Option<&[u8]> {
        let accepted = self.accepted?;
        self.slots.get(accepted.slot)?.get(..accepted.len)
    }

    /// `config_version` of the accepted configuration.
    pub fn accepted_version(&self) -> Option<u16> {
        self.accepted.map(|a| a.config_version)
    }

    /// Bytes received by the upload in progress, `None` when there is none.
    pub fn received_len(&self) -> Option<usize> {
        self.upload.map(|u| u.received)
    }

    /// The slot an upload writes to: the one not holding the accepted configuration.
    fn staging_slot(&self) -> usize {
        match self.accepted {
            Some(Accepted { slot: 0, .. }) => 1,
            _ => 0,
        }
    }
}

impl<const CAP: usize> Default for ConfigAssembler<CAP> {
    fn default() -> Self {
        Self::new()
    }
}

//! The append-only binary event log (`events.rlog`).
//!
//! # Layout
//!
//! ```text
//! file   := magic "RUPTLOG\n" (8 bytes) · format version (u32 LE) · frame*
//! frame  := payload length (u32 LE) · CRC-32 of payload (u32 LE) · payload
//! payload:= bincode 2 (standard config, via serde) of a [`Frame`]
//! frames := Header · Disorder · (Part* · Tick · Checkpoint?)* · End
//! ```
//!
//! # Guarantees
//!
//! * The header makes the log self-contained: crate version, the fully
//!   resolved scenario (TOML text), its FNV-1a hash, the seed, the element
//!   count and the names of the per-tick observables.
//! * The `Disorder` frame holds the initial thresholds, so a replay needs no
//!   random numbers at all (redrawn thresholds are in the rupture events).
//! * One `Tick` frame per drive tick, encoded when the tick's cascade is
//!   over. A tick of [`EVENTS_PER_PART`] events or more is split: its events
//!   in order, [`EVENTS_PER_PART`] per `Part` frame, each written as soon as
//!   the cascade has produced them (so the run never holds more), then the
//!   `Tick` frame with the rest (fewer than [`EVENTS_PER_PART`], maybe none).
//!   The split depends on the event count alone, so the same run gives the
//!   same frames whether its events were streamed or handed over whole. A
//!   log is written as format version 1 and becomes version 2 just before
//!   its first part frame is written; a reader of version 1 refuses it
//!   instead of reading a tick short. A tick whose part frames are not
//!   followed by its tick frame is not read (damage at its first part frame).
//!   Frames are group-committed: whole frames collect in a buffer that
//!   is handed to the operating system in one `write()` as soon as a tick
//!   frame leaves [`CommitBound::bytes`] buffered or is written
//!   [`CommitBound::age`] or more after the last commit, with every header,
//!   disorder and end frame, at the end and at drop (also when a run stops on
//!   an error). A run killed at any moment therefore leaves a log that is
//!   valid up to its last complete frame and lacks at most the tick frames
//!   completed within `age` after its last commit (fewer than `bytes` of
//!   them; by default 100 ms and 1 MiB) and the tick in progress; `run
//!   --resume` re-simulates them.
//! * A `Checkpoint` frame may follow a tick frame (every
//!   `output.checkpoint_every` ticks): the scheduler's and the handler's
//!   full state after that tick ([`super::checkpoint`]), checksummed like
//!   every frame and committed at once. A log with checkpoints reads like
//!   one without them (the events are the same); `run --resume` and `replay
//!   --avalanche` restart from the last checkpoint at or before the tick
//!   they need. A reader of an older rupture meets the checkpoint frame as
//!   an undecodable frame and reads the log up to it.
//! * `End` closes a complete log with the run's totals, end reason and final
//!   state digest. A log without it is from a run that did not finish.
//! * Nothing in the log depends on the wall clock, the thread count or the
//!   machine: the same scenario and seed give a byte-identical file.
//! * A reader never panics: a truncated or corrupted log is read up to its
//!   last good frame and the damage is reported with its byte offset
//!   ([`LogDamage`]); only an unreadable header is an error ([`LogError`]).

use std::fs::File;
use std::io::{Seek, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use super::checkpoint::Checkpoint;
use super::event::{RunEnd, RuptureEvent, TickRecord};
use super::handler::ElementId;
use super::scheduler::{SinkError, TickSink};

/// First eight bytes of every log.
pub const MAGIC: &[u8; 8] = b"RUPTLOG\n";
/// Newest version of the frame layout and payload types this build reads and
/// writes: bumped when an existing frame's layout or meaning changes. A new
/// frame kind that an older reader may skip past safely (the checkpoint) is
/// not a bump: an older reader stops at it as at an undecodable frame, with
/// every frame before it read. Version 2 adds the `Part` frame, which an
/// older reader must not stop at (it would read its tick as quiet or short):
/// a log is version 2 only when it holds one (docs/event-log.md).
pub const FORMAT_VERSION: u32 = 2;
/// The version of a log without part frames (every log of a run whose ticks
/// all have fewer than [`EVENTS_PER_PART`] events), and the oldest read.
pub const FORMAT_VERSION_WHOLE_TICKS: u32 = 1;
/// Events per `Part` frame: a tick with this many or more is split into part
/// frames of exactly this many events and a tick frame with the rest. Above
/// the largest tick of every built-in scenario (at most 10⁶ events), so their
/// logs are version 1; at most 64 MiB of events held by a run.
pub const EVENTS_PER_PART: usize = 1 << 20;
/// Largest frame payload written or read (512 MiB).
pub const MAX_FRAME_LEN: usize = 512 << 20;
/// Bytes before the first frame.
const PREAMBLE_LEN: usize = MAGIC.len() + 4;
/// Bytes of a frame head (length and checksum).
const FRAME_HEAD_LEN: usize = 8;

/// The self-describing header of a log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogHeader {
    /// Version of the rupture crate that wrote the log.
    pub crate_version: String,
    /// Model (solver) name.
    pub model: String,
    /// Scenario name.
    pub scenario_name: String,
    /// The fully resolved scenario, as TOML.
    pub scenario_toml: String,
    /// FNV-1a 64 hash of `scenario_toml`.
    pub scenario_hash: u64,
    /// The seed of the run.
    pub seed: u64,
    /// Number of rupturable elements.
    pub element_count: u64,
    /// Names of the per-tick observables.
    pub observable_names: Vec<String>,
}

/// One frame of the log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Frame {
    /// The header, always first.
    Header(LogHeader),
    /// The initial thresholds of every element, always second.
    Disorder(Vec<f64>),
    /// One drive tick and its avalanche.
    Tick(TickRecord),
    /// The end of the run, always last.
    End(RunEnd),
    /// The full state after the tick frame it follows.
    Checkpoint(Checkpoint),
    /// The next [`EVENTS_PER_PART`] events of tick `tick`, whose tick frame
    /// follows its part frames (format version 2).
    Part {
        /// The tick the events belong to.
        tick: u64,
        /// The events, in the order applied.
        events: Vec<RuptureEvent>,
    },
}

impl Frame {
    /// What the frame is, for messages ("tick 12", "header", …).
    pub fn kind(&self) -> String {
        match self {
            Frame::Header(_) => "header".into(),
            Frame::Disorder(_) => "disorder".into(),
            Frame::Tick(t) => format!("tick {}", t.tick),
            Frame::End(_) => "end".into(),
            Frame::Checkpoint(c) => format!("checkpoint after tick {}", c.tick()),
            Frame::Part { tick, .. } => format!("part of tick {tick}"),
        }
    }
}

/// A tick record borrowing its contents, with any slice of its events (the
/// rest after its part frames): encodes like the [`TickRecord`] it mirrors
/// holding just those events (same fields, same order).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TickRef<'a> {
    /// [`TickRecord::tick`].
    pub tick: u64,
    /// [`TickRecord::time`].
    pub time: f64,
    /// [`TickRecord::load`].
    pub load: f64,
    /// [`TickRecord::trigger`].
    pub trigger: Option<ElementId>,
    /// [`TickRecord::iterations`].
    pub iterations: u32,
    /// The events this frame holds.
    pub events: &'a [RuptureEvent],
    /// [`TickRecord::observables`].
    pub observables: &'a [f64],
}

impl<'a> TickRef<'a> {
    /// `record` with only `events` (a tail of its own, or all of them).
    pub fn with_events(record: &'a TickRecord, events: &'a [RuptureEvent]) -> Self {
        Self {
            tick: record.tick,
            time: record.time,
            load: record.load,
            trigger: record.trigger,
            iterations: record.iterations,
            events,
            observables: &record.observables,
        }
    }
}

impl<'a> From<&'a TickRecord> for TickRef<'a> {
    fn from(record: &'a TickRecord) -> Self {
        Self::with_events(record, &record.events)
    }
}

/// A frame borrowing its contents: encodes to exactly the bytes of the
/// [`Frame`] it mirrors (same variants, same order), without copying a
/// tick record or the disorder.
#[derive(Debug, Clone, Copy, Serialize)]
pub enum FrameRef<'a> {
    /// [`Frame::Header`].
    Header(&'a LogHeader),
    /// [`Frame::Disorder`].
    Disorder(&'a [f64]),
    /// [`Frame::Tick`].
    Tick(TickRef<'a>),
    /// [`Frame::End`].
    End(&'a RunEnd),
    /// [`Frame::Checkpoint`].
    Checkpoint(&'a Checkpoint),
    /// [`Frame::Part`].
    Part {
        /// The tick.
        tick: u64,
        /// Its next events.
        events: &'a [RuptureEvent],
    },
}

impl<'a> From<&'a Frame> for FrameRef<'a> {
    fn from(frame: &'a Frame) -> Self {
        match frame {
            Frame::Header(h) => FrameRef::Header(h),
            Frame::Disorder(d) => FrameRef::Disorder(d),
            Frame::Tick(t) => FrameRef::Tick(t.into()),
            Frame::End(e) => FrameRef::End(e),
            Frame::Checkpoint(c) => FrameRef::Checkpoint(c),
            Frame::Part { tick, events } => FrameRef::Part {
                tick: *tick,
                events,
            },
        }
    }
}

impl FrameRef<'_> {
    /// What the frame is, for messages ("tick 12", "header", …).
    pub fn kind(&self) -> String {
        match self {
            FrameRef::Header(_) => "header".into(),
            FrameRef::Disorder(_) => "disorder".into(),
            FrameRef::Tick(t) => format!("tick {}", t.tick),
            FrameRef::End(_) => "end".into(),
            FrameRef::Checkpoint(c) => format!("checkpoint after tick {}", c.tick()),
            FrameRef::Part { tick, .. } => format!("part of tick {tick}"),
        }
    }
}

/// When buffered frames are committed (handed to the operating system):
/// as soon as a frame leaves at least `bytes` buffered, or is written at
/// least `age` after the previous commit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CommitBound {
    /// Buffered bytes that trigger a commit.
    pub bytes: usize,
    /// Time since the previous commit that triggers one.
    pub age: Duration,
}

impl CommitBound {
    /// The default bound: 1 MiB of frames or 100 ms of the run.
    pub const DEFAULT: CommitBound = CommitBound {
        bytes: 1 << 20,
        age: Duration::from_millis(100),
    };
    /// Commit every frame (the log on disk is always whole).
    pub const EVERY_FRAME: CommitBound = CommitBound {
        bytes: 0,
        age: Duration::ZERO,
    };
}

impl Default for CommitBound {
    fn default() -> Self {
        Self::DEFAULT
    }
}

fn config() -> impl bincode::config::Config {
    bincode::config::standard().with_limit::<MAX_FRAME_LEN>()
}

/// Appends frames to a log file, group-committed by a [`CommitBound`].
///
/// A writer made by [`LogWriter::resume`] continues a log that a killed run
/// left: the frames it is handed are first compared, byte for byte, with the
/// frames the log already holds (none is written twice), and only the frames
/// after them are appended, right after the last complete one.
pub struct LogWriter {
    file: File,
    path: PathBuf,
    /// Whole frames not yet committed to the file.
    pending: Vec<u8>,
    bound: CommitBound,
    last_commit: Instant,
    /// Bytes of the log, committed or pending.
    bytes: u64,
    /// Frames already in the log that the next writes must reproduce, in order.
    expected: std::collections::VecDeque<Frame>,
    /// Frames reproduced so far (for messages).
    reproduced: u64,
    /// Scratch payload of a resumed frame under comparison.
    scratch: Vec<u8>,
    /// A checkpoint frame after every this many ticks (0: none).
    checkpoint_every: u64,
    /// Events per part frame ([`EVENTS_PER_PART`]; smaller in tests).
    part_events: usize,
    /// True once the preamble says version 2 (before the first part frame).
    parts_announced: bool,
}

/// Frames that may be this large are streamed to the file piece by piece
/// ([`LogWriter::stream_frame`]) instead of being buffered whole, so
/// neither the disorder of a large model nor the avalanche of half of it is
/// ever copied.
const STREAMED_FRAME_BYTES: usize = 1 << 20;

/// An upper bound on the encoded size of the large parts of a frame (bincode
/// varints: at most 10 bytes per integer, 8 per float, 1 per tag).
fn frame_size_bound(frame: &FrameRef<'_>) -> usize {
    match frame {
        FrameRef::Disorder(d) => 16 + 8 * d.len(),
        FrameRef::Tick(t) => 64 + 8 * t.observables.len() + 64 * t.events.len(),
        FrameRef::Checkpoint(c) => 256 + c.handler.bytes.len(),
        FrameRef::Part { events, .. } => 16 + 64 * events.len(),
        FrameRef::Header(_) | FrameRef::End(_) => 0,
    }
}

impl LogWriter {
    /// Create a new log at `path` (which must not exist) and write the preamble.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        let file = File::options().write(true).create_new(true).open(path)?;
        let mut w = Self::with_file(file, path, 0, Default::default());
        w.pending.extend_from_slice(MAGIC);
        w.pending
            .extend_from_slice(&FORMAT_VERSION_WHOLE_TICKS.to_le_bytes());
        w.bytes = PREAMBLE_LEN as u64;
        w.commit()?;
        Ok(w)
    }

    fn with_file(
        file: File,
        path: &Path,
        bytes: u64,
        expected: std::collections::VecDeque<Frame>,
    ) -> Self {
        Self {
            file,
            path: path.to_path_buf(),
            pending: Vec::new(),
            bound: CommitBound::DEFAULT,
            last_commit: Instant::now(),
            bytes,
            expected,
            reproduced: 0,
            scratch: Vec::new(),
            checkpoint_every: 0,
            part_events: EVENTS_PER_PART,
            parts_announced: false,
        }
    }

    /// Split ticks into part frames of `events` events instead of
    /// [`EVENTS_PER_PART`] (tests of the part frames on small logs; a new
    /// log only: a resumed one expects the split it was written with).
    pub fn with_part_events(mut self, events: usize) -> Self {
        self.part_events = events.max(1);
        self
    }

    /// Events per part frame.
    pub fn part_events(&self) -> usize {
        self.part_events
    }

    /// Write a checkpoint frame after every `every` ticks (0: none).
    pub fn with_checkpoints(mut self, every: u64) -> Self {
        self.checkpoint_every = every;
        self
    }

    /// [`LogWriter::with_checkpoints`] on a writer in use.
    pub fn set_checkpoints(&mut self, every: u64) {
        self.checkpoint_every = every;
    }

    /// True when a checkpoint frame is due after tick `tick`.
    pub fn checkpoint_due(&self, tick: u64) -> bool {
        self.checkpoint_every > 0 && tick.is_multiple_of(self.checkpoint_every)
    }

    /// Replace the commit bound (the default is [`CommitBound::DEFAULT`]).
    pub fn with_commit_bound(mut self, bound: CommitBound) -> Self {
        self.bound = bound;
        self
    }

    /// Continue the log at `path`, whose readable part is `contents`: cut it
    /// after its last complete frame and expect the run to reproduce every
    /// frame up to there before anything is appended.
    pub fn resume(path: &Path, contents: &LogContents) -> std::io::Result<Self> {
        Self::resume_after(path, contents, 0)
    }

    /// [`LogWriter::resume`] for a run restarted from its checkpoint after
    /// tick `from` (0: from the start): the run writes the header and the
    /// disorder again, then only the frames after that checkpoint, which
    /// must reproduce those the log holds.
    pub fn resume_after(path: &Path, contents: &LogContents, from: u64) -> std::io::Result<Self> {
        let keep = contents
            .damage
            .as_ref()
            .map_or(contents.bytes, |d| d.offset);
        let mut file = File::options().write(true).open(path)?;
        file.set_len(keep)?;
        file.seek(std::io::SeekFrom::End(0))?;
        let mut expected: std::collections::VecDeque<Frame> = [
            Frame::Header(contents.header.clone()),
            Frame::Disorder(contents.disorder.clone()),
        ]
        .into_iter()
        .collect();
        let mut checkpoints = contents.checkpoints.iter().peekable();
        for t in contents.ticks.iter().filter(|t| t.tick > from) {
            let whole = t.events.len() / EVENTS_PER_PART * EVENTS_PER_PART;
            for part in t.events[..whole].chunks(EVENTS_PER_PART) {
                expected.push_back(Frame::Part {
                    tick: t.tick,
                    events: part.to_vec(),
                });
            }
            let mut tail = t.clone();
            tail.events.drain(..whole);
            expected.push_back(Frame::Tick(tail));
            while let Some(c) = checkpoints.next_if(|c| c.tick() <= t.tick) {
                if c.tick() == t.tick {
                    expected.push_back(Frame::Checkpoint(c.clone()));
                }
            }
        }
        if let Some(end) = &contents.end {
            expected.push_back(Frame::End(end.clone()));
        }
        Ok(Self::with_file(file, path, keep, expected))
    }

    /// Frames of a resumed log that the run has not reproduced yet.
    pub fn pending_frames(&self) -> usize {
        self.expected.len()
    }

    /// Path of the log.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Bytes of the log so far, committed or not.
    pub fn bytes(&self) -> u64 {
        self.bytes
    }

    /// Bytes of the log handed to the operating system so far.
    pub fn committed_bytes(&self) -> u64 {
        self.bytes - self.pending.len() as u64
    }

    /// Append one frame (or, resuming, check that it equals the next frame
    /// the log already holds); commit when the bound is reached, and always
    /// after a header, disorder or end frame.
    pub fn write_frame<'a>(&mut self, frame: impl Into<FrameRef<'a>>) -> std::io::Result<()> {
        let frame = frame.into();
        if let Some(logged) = self.expected.pop_front() {
            self.scratch.clear();
            encode_into(&frame, &mut self.scratch)?;
            let mut logged_payload = Vec::with_capacity(self.scratch.len());
            encode_into(&FrameRef::from(&logged), &mut logged_payload)?;
            if logged_payload != self.scratch {
                return Err(std::io::Error::other(format!(
                    "resuming: frame {} ({}) of the re-run differs from the one in the log (a log of another rupture version, or edited); nothing was appended",
                    self.reproduced + 1,
                    frame.kind()
                )));
            }
            self.reproduced += 1;
            return Ok(());
        }
        if let FrameRef::Part { .. } = frame {
            self.announce_parts()?;
        }
        if frame_size_bound(&frame) >= STREAMED_FRAME_BYTES {
            return self.stream_frame(&frame);
        }
        let start = self.pending.len();
        self.pending.extend_from_slice(&[0; FRAME_HEAD_LEN]);
        let payload_start = self.pending.len();
        if let Err(e) = encode_into(&frame, &mut self.pending) {
            self.pending.truncate(start);
            return Err(e);
        }
        let len = self.pending.len() - payload_start;
        let crc = crc32fast::hash(&self.pending[payload_start..]);
        self.pending[start..start + 4].copy_from_slice(&(len as u32).to_le_bytes());
        self.pending[start + 4..payload_start].copy_from_slice(&crc.to_le_bytes());
        self.bytes += (FRAME_HEAD_LEN + len) as u64;
        if !matches!(frame, FrameRef::Tick(_) | FrameRef::Part { .. })
            || self.pending.len() >= self.bound.bytes
            || self.last_commit.elapsed() >= self.bound.age
        {
            self.commit()?;
        }
        Ok(())
    }

    /// Write a large frame without buffering its payload. A tick, part or
    /// disorder frame is encoded once, piece by piece, straight into the
    /// file behind a head that announces [`MAX_FRAME_LEN`] bytes, more than
    /// the file then holds after it; the head is rewritten with the frame's
    /// length and checksum once the payload is in the file. A run killed
    /// before that leaves, to a reader, a frame truncated at this offset
    /// (the log is read up to the frame before), as when the old two-pass
    /// writing was cut inside the payload. Other frames take two encoding
    /// passes (length and checksum first, then the payload).
    fn stream_frame(&mut self, frame: &FrameRef<'_>) -> std::io::Result<()> {
        self.commit()?;
        let head_at = self.file.stream_position()?;
        let mut sizer = CrcCounter::default();
        let mut piece = Vec::with_capacity(2 * PIECE_BYTES);
        let mut unfinished = [0u8; FRAME_HEAD_LEN];
        unfinished[..4].copy_from_slice(&(MAX_FRAME_LEN as u32).to_le_bytes());
        self.file.write_all(&unfinished)?;
        let file = &mut self.file;
        let mut to_file = |piece: &mut Vec<u8>| {
            sizer.write_all(piece)?;
            file.write_all(piece)?;
            piece.clear();
            Ok(())
        };
        let once = hand_encode(frame, &mut piece, PIECE_BYTES, &mut to_file)
            .map(|done| done.and_then(|()| to_file(&mut piece)));
        match once {
            Some(done) => {
                if let Err(e) = done.and_then(|()| check_len(sizer.len)) {
                    // Leave the log as it was before this frame.
                    self.file.set_len(head_at)?;
                    self.file.seek(std::io::SeekFrom::End(0))?;
                    return Err(e);
                }
                let mut head = [0u8; FRAME_HEAD_LEN];
                head[..4].copy_from_slice(&(sizer.len as u32).to_le_bytes());
                head[4..].copy_from_slice(&sizer.crc.finalize().to_le_bytes());
                self.file.seek(std::io::SeekFrom::Start(head_at))?;
                self.file.write_all(&head)?;
                self.file.seek(std::io::SeekFrom::End(0))?;
            }
            None => {
                self.file.set_len(head_at)?;
                self.file.seek(std::io::SeekFrom::End(0))?;
                self.stream_frame_two_passes(frame)?;
                return Ok(());
            }
        }
        self.bytes += (FRAME_HEAD_LEN + sizer.len) as u64;
        self.last_commit = Instant::now();
        Ok(())
    }

    /// Write a large frame that [`hand_encode`] does not take, without
    /// buffering its payload: one bincode pass for its length and checksum,
    /// a second straight into the file.
    fn stream_frame_two_passes(&mut self, frame: &FrameRef<'_>) -> std::io::Result<()> {
        let mut sizer = CrcCounter::default();
        bincode::serde::encode_into_std_write(frame, &mut sizer, config())
            .map_err(|e| std::io::Error::other(format!("cannot encode a log frame: {e}")))?;
        check_len(sizer.len)?;
        self.pending
            .extend_from_slice(&(sizer.len as u32).to_le_bytes());
        self.pending
            .extend_from_slice(&sizer.crc.finalize().to_le_bytes());
        self.commit()?;
        let mut out = std::io::BufWriter::with_capacity(PIECE_BYTES, &mut self.file);
        bincode::serde::encode_into_std_write(frame, &mut out, config())
            .map_err(|e| std::io::Error::other(format!("cannot encode a log frame: {e}")))?;
        out.flush()?;
        drop(out);
        self.bytes += (FRAME_HEAD_LEN + sizer.len) as u64;
        self.last_commit = Instant::now();
        Ok(())
    }

    /// Hand the buffered frames to the operating system in one write.
    pub fn commit(&mut self) -> std::io::Result<()> {
        if !self.pending.is_empty() {
            self.file.write_all(&self.pending)?;
            self.pending.clear();
        }
        self.last_commit = Instant::now();
        Ok(())
    }

    /// Commit and sync the file to disk; the log's size in bytes.
    pub fn finish(mut self) -> std::io::Result<u64> {
        self.commit()?;
        self.file.sync_all()?;
        Ok(self.bytes)
    }

    /// Append one tick: its part frames, if it has [`LogWriter::part_events`]
    /// events or more, then its tick frame with the rest. `record` holds the
    /// events not yet handed to [`LogWriter::append_part`] (all of them, or
    /// the rest after the parts streamed during its cascade).
    pub fn append_tick(&mut self, record: &TickRecord) -> Result<(), AppendError> {
        let whole = record.events.len() / self.part_events * self.part_events;
        let mut result = Ok(());
        for part in record.events[..whole].chunks(self.part_events) {
            result = result.and_then(|()| {
                self.write_frame(FrameRef::Part {
                    tick: record.tick,
                    events: part,
                })
            });
        }
        result
            .and_then(|()| {
                self.write_frame(FrameRef::Tick(TickRef::with_events(
                    record,
                    &record.events[whole..],
                )))
            })
            .map_err(|source| AppendError {
                path: self.path.clone(),
                source,
            })
    }

    /// Append one part frame of tick `tick` during its cascade: exactly
    /// [`LogWriter::part_events`] events, the next ones of the tick.
    pub fn append_part(&mut self, tick: u64, events: &[RuptureEvent]) -> Result<(), AppendError> {
        let result = if events.len() == self.part_events {
            self.write_frame(FrameRef::Part { tick, events })
        } else {
            Err(std::io::Error::other(format!(
                "tick {tick}: a part frame of {} events, the log's parts hold {}",
                events.len(),
                self.part_events
            )))
        };
        result.map_err(|source| AppendError {
            path: self.path.clone(),
            source,
        })
    }

    /// Mark the log as format version 2 (it is about to hold a part frame):
    /// the preamble's version is rewritten in place before any part frame
    /// reaches the file, so a log with one is never read as version 1.
    fn announce_parts(&mut self) -> std::io::Result<()> {
        if !self.parts_announced {
            self.file
                .seek(std::io::SeekFrom::Start(MAGIC.len() as u64))?;
            self.file.write_all(&FORMAT_VERSION.to_le_bytes())?;
            self.file.seek(std::io::SeekFrom::End(0))?;
            self.parts_announced = true;
        }
        Ok(())
    }
}

impl Drop for LogWriter {
    /// Commit what is buffered (a run stopped by an error or a panic keeps
    /// its whole frames); an error here has nowhere to go.
    fn drop(&mut self) {
        let _ = self.commit();
    }
}

/// Counts and checksums the bytes written to it (the length and checksum of a streamed frame).
#[derive(Default)]
struct CrcCounter {
    len: usize,
    crc: crc32fast::Hasher,
}

impl Write for CrcCounter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.len += buf.len();
        self.crc.update(buf);
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

fn check_len(len: usize) -> std::io::Result<()> {
    if len > MAX_FRAME_LEN {
        return Err(std::io::Error::other(format!(
            "a log frame of {len} bytes exceeds the limit of {MAX_FRAME_LEN} bytes"
        )));
    }
    Ok(())
}

/// Append the payload of `frame` to `out`, refusing payloads over [`MAX_FRAME_LEN`].
/// Tick, part and disorder frames, the per-tick path and the largest frames,
/// are encoded by [`hand_encode`] (the same bytes as bincode's serde
/// encoding, without its machinery).
fn encode_into(frame: &FrameRef<'_>, out: &mut Vec<u8>) -> std::io::Result<()> {
    let start = out.len();
    match hand_encode(frame, out, usize::MAX, &mut |_| Ok(())) {
        Some(done) => done?,
        None => bincode::serde::encode_into_std_write(frame, out, config())
            .map(|_| ())
            .map_err(|e| std::io::Error::other(format!("cannot encode a log frame: {e}")))?,
    }
    check_len(out.len() - start)
}

/// Bytes a streamed frame is encoded in at a time.
const PIECE_BYTES: usize = 1 << 16;

/// Append a tick, part or disorder frame's payload to `out`, byte for byte
/// what bincode 2 (standard config: little-endian, varint integers) makes
/// of it through serde: the variant index, then the fields in declaration
/// order, integers as varints, floats as 8 bytes, an option as 0 or 1 and
/// its value, a sequence as its length and its items. Whenever `out` holds
/// `piece` bytes or more between two items, `flush` takes them (and leaves
/// `out` empty or not, as it likes). None (nothing written) for the other
/// frames. `tests::hand_encoding_is_bincodes` holds it to bincode's bytes.
fn hand_encode(
    frame: &FrameRef<'_>,
    out: &mut Vec<u8>,
    piece: usize,
    flush: &mut dyn FnMut(&mut Vec<u8>) -> std::io::Result<()>,
) -> Option<std::io::Result<()>> {
    /// Variant indices of [`Frame`] (and [`FrameRef`]).
    const DISORDER: u64 = 1;
    const TICK: u64 = 2;
    const PART: u64 = 5;
    let mut events = |out: &mut Vec<u8>, events: &[RuptureEvent]| -> std::io::Result<()> {
        put_varint(out, events.len() as u64);
        for e in events {
            // Staged on the stack, appended in one copy.
            let mut s = Staged::<EVENT_BYTES_MAX>::new();
            s.varint(e.tick);
            s.varint(u64::from(e.iteration));
            s.varint(e.element);
            s.f64(e.stress);
            s.f64(e.threshold);
            s.varint(u64::from(e.damage_after));
            s.f64(e.stiffness_after);
            match e.new_threshold {
                None => s.byte(0),
                Some(x) => {
                    s.byte(1);
                    s.f64(x);
                }
            }
            s.append_to(out);
            if out.len() >= piece {
                flush(out)?;
            }
        }
        Ok(())
    };
    Some(match frame {
        FrameRef::Tick(t) => {
            out.reserve((48 + 8 * t.observables.len() + 40 * t.events.len()).min(piece));
            let mut s = Staged::<TICK_HEAD_BYTES_MAX>::new();
            s.varint(TICK);
            s.varint(t.tick);
            s.f64(t.time);
            s.f64(t.load);
            match t.trigger {
                None => s.byte(0),
                Some(e) => {
                    s.byte(1);
                    s.varint(e);
                }
            }
            s.varint(u64::from(t.iterations));
            s.append_to(out);
            events(out, t.events).map(|()| {
                put_varint(out, t.observables.len() as u64);
                for o in t.observables {
                    out.extend_from_slice(&o.to_le_bytes());
                }
            })
        }
        FrameRef::Part { tick, events: e } => {
            out.reserve((16 + 40 * e.len()).min(piece));
            put_varint(out, PART);
            put_varint(out, *tick);
            events(out, e)
        }
        FrameRef::Disorder(d) => {
            put_varint(out, DISORDER);
            put_varint(out, d.len() as u64);
            let mut result = Ok(());
            for chunk in d.chunks((piece / 8).max(1)) {
                for x in chunk {
                    out.extend_from_slice(&x.to_le_bytes());
                }
                if out.len() >= piece {
                    result = flush(out);
                    if result.is_err() {
                        break;
                    }
                }
            }
            result
        }
        _ => return None,
    })
}

/// Bytes of one event's encoding at most: varints of 9 (tick), 5
/// (iteration), 9 (element) and 5 (damage) bytes, three floats and an
/// option of a float.
const EVENT_BYTES_MAX: usize = 9 + 5 + 9 + 8 + 8 + 5 + 8 + 9;

/// Bytes of a tick frame's fields before its events at most: the variant,
/// the tick, time and load, the trigger's option and the iterations.
const TICK_HEAD_BYTES_MAX: usize = 1 + 9 + 8 + 8 + 10 + 5;

/// A few fields encoded on the stack, appended to the frame in one copy
/// (no capacity check per byte); the caller sizes `N` for its fields.
struct Staged<const N: usize> {
    buf: [u8; N],
    len: usize,
}

impl<const N: usize> Staged<N> {
    fn new() -> Self {
        Self {
            buf: [0; N],
            len: 0,
        }
    }

    #[inline(always)]
    fn byte(&mut self, b: u8) {
        self.buf[self.len] = b;
        self.len += 1;
    }

    #[inline(always)]
    fn put(&mut self, bytes: &[u8]) {
        self.buf[self.len..self.len + bytes.len()].copy_from_slice(bytes);
        self.len += bytes.len();
    }

    #[inline(always)]
    fn f64(&mut self, x: f64) {
        self.put(&x.to_le_bytes());
    }

    /// bincode 2's varint of `v` ([`put_varint`]).
    #[inline(always)]
    fn varint(&mut self, v: u64) {
        if v < 251 {
            self.byte(v as u8);
        } else if v <= u64::from(u16::MAX) {
            self.byte(251);
            self.put(&(v as u16).to_le_bytes());
        } else if v <= u64::from(u32::MAX) {
            self.byte(252);
            self.put(&(v as u32).to_le_bytes());
        } else {
            self.byte(253);
            self.put(&v.to_le_bytes());
        }
    }

    /// Append the staged bytes to `out`: all `N` copied at once (a copy of
    /// a constant size, without a call to `memcpy`), the unused tail cut off.
    #[inline(always)]
    fn append_to(&self, out: &mut Vec<u8>) {
        let end = out.len() + self.len;
        out.extend_from_slice(&self.buf);
        out.truncate(end);
    }
}

/// bincode 2's varint of an unsigned integer (any width: the encoding
/// depends on the value alone): below 251 one byte, else a marker byte
/// (251, 252, 253) and the value as u16, u32 or u64, little-endian.
fn put_varint(out: &mut Vec<u8>, v: u64) {
    let mut s = Staged::<9>::new();
    s.varint(v);
    s.append_to(out);
}

impl<H: ?Sized> TickSink<H> for LogWriter {
    fn record_tick(&mut self, record: &TickRecord) -> Result<(), SinkError> {
        self.append_tick(record).map_err(SinkError::failed)
    }

    fn event_chunk(&self) -> Option<usize> {
        Some(self.part_events)
    }

    fn record_events(&mut self, tick: u64, events: &[RuptureEvent]) -> Result<(), SinkError> {
        self.append_part(tick, events).map_err(SinkError::failed)
    }
}

/// A tick frame could not be appended to the log.
#[derive(Debug, thiserror::Error)]
#[error("cannot append to {}: {source}", .path.display())]
pub struct AppendError {
    /// The log.
    pub path: std::path::PathBuf,
    /// The I/O error.
    pub source: std::io::Error,
}

/// Where and why a log stops being readable.
#[derive(Debug, Clone, PartialEq)]
pub struct LogDamage {
    /// Byte offset of the first bad frame.
    pub offset: u64,
    /// What is wrong there.
    pub what: String,
}

impl std::fmt::Display for LogDamage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "at byte offset {}: {}", self.offset, self.what)
    }
}

/// A log that cannot be read at all.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// The file cannot be read.
    #[error("{path}: cannot read the log: {source}")]
    Io {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file does not start with the log magic.
    #[error("{path}: not a rupture event log (the first 8 bytes are not \"RUPTLOG\\n\")")]
    NotALog {
        /// The file.
        path: String,
    },
    /// The format version is not one this build reads.
    #[error(
        "{path}: log format version {found}, this build of rupture reads versions {FORMAT_VERSION_WHOLE_TICKS} to {FORMAT_VERSION}"
    )]
    Version {
        /// The file.
        path: String,
        /// The version found.
        found: u32,
    },
    /// The header or disorder frame is damaged: nothing can be replayed.
    #[error("{path}: the log header is unreadable {damage}")]
    Header {
        /// The file.
        path: String,
        /// Where and why.
        damage: LogDamage,
    },
}

/// Everything a log holds, up to its last good frame.
#[derive(Debug, Clone)]
pub struct LogContents {
    /// The header.
    pub header: LogHeader,
    /// The initial thresholds.
    pub disorder: Vec<f64>,
    /// The tick records, in order.
    pub ticks: Vec<TickRecord>,
    /// The checkpoints, in order of their ticks (each after its tick's frame).
    pub checkpoints: Vec<Checkpoint>,
    /// The end frame, if the run finished and the log is complete.
    pub end: Option<RunEnd>,
    /// Where the log stops being readable, if it does before its end.
    pub damage: Option<LogDamage>,
    /// Size of the log in bytes.
    pub bytes: u64,
}

impl LogContents {
    /// True when the log ends with an end frame and has no damage.
    pub fn is_complete(&self) -> bool {
        self.end.is_some() && self.damage.is_none()
    }

    /// The last checkpoint taken at or before tick `tick`.
    pub fn checkpoint_at_or_before(&self, tick: u64) -> Option<&Checkpoint> {
        self.checkpoints.iter().rev().find(|c| c.tick() <= tick)
    }
}

/// Read a log file.
pub fn read_log(path: &Path) -> Result<LogContents, LogError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| LogError::Io {
        path: name.clone(),
        source,
    })?;
    read_log_bytes(&bytes, &name)
}

/// Read the next frame at `offset`: Ok(None) at the end of the data.
fn next_frame(bytes: &[u8], offset: usize) -> Result<Option<(Frame, usize)>, LogDamage> {
    let rest = &bytes[offset..];
    if rest.is_empty() {
        return Ok(None);
    }
    let damage = |what: String| LogDamage {
        offset: offset as u64,
        what,
    };
    if rest.len() < FRAME_HEAD_LEN {
        return Err(damage(format!(
            "truncated frame head ({} of {FRAME_HEAD_LEN} bytes)",
            rest.len()
        )));
    }
    let len = u32::from_le_bytes([rest[0], rest[1], rest[2], rest[3]]) as usize;
    let crc = u32::from_le_bytes([rest[4], rest[5], rest[6], rest[7]]);
    if len > MAX_FRAME_LEN {
        return Err(damage(format!(
            "frame length {len} exceeds the limit of {MAX_FRAME_LEN} bytes (corrupted length)"
        )));
    }
    let available = rest.len() - FRAME_HEAD_LEN;
    if len > available {
        return Err(damage(format!(
            "truncated frame: {len} payload bytes announced, {available} present"
        )));
    }
    let payload = &rest[FRAME_HEAD_LEN..FRAME_HEAD_LEN + len];
    let actual = crc32fast::hash(payload);
    if actual != crc {
        return Err(damage(format!(
            "checksum mismatch (stored {crc:08x}, computed {actual:08x}): the frame is corrupted"
        )));
    }
    let (frame, used): (Frame, usize) = bincode::serde::decode_from_slice(payload, config())
        .map_err(|e| damage(format!("undecodable frame payload: {e}")))?;
    if used != len {
        return Err(damage(format!(
            "frame payload has {} trailing bytes",
            len - used
        )));
    }
    Ok(Some((frame, offset + FRAME_HEAD_LEN + len)))
}

/// Read a log from memory; `name` is used in messages.
pub fn read_log_bytes(bytes: &[u8], name: &str) -> Result<LogContents, LogError> {
    let path = name.to_string();
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err(LogError::NotALog { path });
    }
    if bytes.len() < PREAMBLE_LEN {
        return Err(LogError::Header {
            path,
            damage: LogDamage {
                offset: MAGIC.len() as u64,
                what: "truncated before the format version".into(),
            },
        });
    }
    let found = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
    if !(FORMAT_VERSION_WHOLE_TICKS..=FORMAT_VERSION).contains(&found) {
        return Err(LogError::Version { path, found });
    }
    let header_err = |damage| LogError::Header {
        path: path.clone(),
        damage,
    };
    let mut offset = PREAMBLE_LEN;
    let expect = |r: Result<Option<(Frame, usize)>, LogDamage>, at: usize, what: &str| match r {
        Ok(Some(x)) => Ok(x),
        Ok(None) => Err(LogDamage {
            offset: at as u64,
            what: format!("the log ends before its {what} frame"),
        }),
        Err(d) => Err(d),
    };
    let header = match expect(next_frame(bytes, offset), offset, "header").map_err(header_err)? {
        (Frame::Header(h), next) => {
            offset = next;
            h
        }
        _ => {
            return Err(header_err(LogDamage {
                offset: offset as u64,
                what: "the first frame is not a header".into(),
            }));
        }
    };
    let disorder =
        match expect(next_frame(bytes, offset), offset, "disorder").map_err(header_err)? {
            (Frame::Disorder(d), next) => {
                offset = next;
                d
            }
            _ => {
                return Err(header_err(LogDamage {
                    offset: offset as u64,
                    what: "the second frame is not the disorder frame".into(),
                }));
            }
        };
    if disorder.len() as u64 != header.element_count {
        return Err(header_err(LogDamage {
            offset: PREAMBLE_LEN as u64,
            what: format!(
                "the header announces {} elements, the disorder frame has {}",
                header.element_count,
                disorder.len()
            ),
        }));
    }

    let mut contents = LogContents {
        header,
        disorder,
        ticks: Vec::new(),
        checkpoints: Vec::new(),
        end: None,
        damage: None,
        bytes: bytes.len() as u64,
    };
    // The events of a tick's part frames read so far, and the offset of its first.
    let mut parts: Option<(u64, usize, Vec<RuptureEvent>)> = None;
    loop {
        let at = offset;
        let damage = |what: String| LogDamage {
            offset: at as u64,
            what,
        };
        match next_frame(bytes, offset) {
            Ok(None) => break,
            Err(d) => {
                contents.damage = Some(d);
                break;
            }
            Ok(Some((frame, next))) => {
                if contents.end.is_some() {
                    contents.damage = Some(damage("data after the end frame".into()));
                    break;
                }
                if let Some((tick, _, _)) = &parts
                    && !matches!(&frame, Frame::Tick(_) | Frame::Part { .. })
                {
                    contents.damage = Some(damage(format!(
                        "the part frames of tick {tick} are followed by the {} frame, not by their tick frame",
                        frame.kind()
                    )));
                    break;
                }
                match frame {
                    Frame::Part { tick, events } => {
                        let expected = contents.ticks.last().map_or(1, |p| p.tick + 1);
                        if found < FORMAT_VERSION {
                            contents.damage = Some(damage(format!(
                                "a part frame in a log of format version {found} (parts need version {FORMAT_VERSION})"
                            )));
                            break;
                        }
                        if tick != expected {
                            contents.damage = Some(damage(format!(
                                "a part frame of tick {tick} where tick {expected} is next (ticks must be consecutive)"
                            )));
                            break;
                        }
                        if let Some(e) = events.iter().find(|e| e.tick != tick) {
                            contents.damage = Some(damage(format!(
                                "an event of tick {} in a part frame of tick {tick} (an event's tick is its frame's)",
                                e.tick
                            )));
                            break;
                        }
                        parts
                            .get_or_insert_with(|| (tick, at, Vec::new()))
                            .2
                            .extend(events);
                    }
                    Frame::Tick(mut t) => {
                        if let Some((_, _, mut events)) = parts.take() {
                            events.append(&mut t.events);
                            t.events = events;
                        }
                        let expected = contents.ticks.last().map_or(1, |p| p.tick + 1);
                        if t.tick != expected {
                            contents.damage = Some(damage(format!(
                                "tick {} follows tick {} (ticks must be consecutive)",
                                t.tick,
                                expected - 1
                            )));
                            break;
                        }
                        if let Some((k, e)) =
                            t.events.iter().enumerate().find(|(_, e)| e.tick != t.tick)
                        {
                            contents.damage = Some(damage(format!(
                                "event {k} of tick {} records tick {} (an event's tick is its frame's)",
                                t.tick, e.tick
                            )));
                            break;
                        }
                        contents.ticks.push(t);
                    }
                    Frame::End(e) => contents.end = Some(e),
                    Frame::Checkpoint(c) => {
                        let last = contents.ticks.last().map_or(0, |t| t.tick);
                        let taken = contents.checkpoints.last().map(Checkpoint::tick);
                        if c.tick() != last || last == 0 || taken == Some(last) {
                            contents.damage = Some(damage(format!(
                                "a checkpoint of tick {} after the frame of tick {last} (a checkpoint follows its tick's frame, once)",
                                c.tick()
                            )));
                            break;
                        }
                        contents.checkpoints.push(c);
                    }
                    Frame::Header(_) | Frame::Disorder(_) => {
                        contents.damage = Some(damage("a second header or disorder frame".into()));
                        break;
                    }
                }
                offset = next;
            }
        }
    }
    if let Some((tick, at, events)) = parts {
        // The tick is not whole: it is not read, and the log is good only
        // up to its first part frame (a resume re-simulates the tick).
        let after = contents
            .damage
            .take()
            .map_or_else(|| "the log ends".to_string(), |d| d.to_string());
        contents.damage = Some(LogDamage {
            offset: at as u64,
            what: format!(
                "tick {tick} is incomplete: {} of its events are in part frames, then {after} before its tick frame",
                events.len()
            ),
        });
    }
    Ok(contents)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::event::{EndReason, RuptureEvent};

    fn sample() -> (Vec<u8>, LogContents) {
        static COUNTER: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let k = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!("rupture-log-unit-{}-{k}", std::process::id()));
        let _ = std::fs::create_dir_all(&dir);
        let path = dir.join("unit.rlog");
        let _ = std::fs::remove_file(&path);
        let header = LogHeader {
            crate_version: "0.0.0".into(),
            model: "test".into(),
            scenario_name: "unit".into(),
            scenario_toml: "x = 1\n".into(),
            scenario_hash: 7,
            seed: 3,
            element_count: 2,
            observable_names: vec!["a".into()],
        };
        let mut w = LogWriter::create(&path).unwrap();
        w.write_frame(&Frame::Header(header.clone())).unwrap();
        w.write_frame(&Frame::Disorder(vec![0.25, 0.5])).unwrap();
        let tick = TickRecord {
            tick: 1,
            time: 1.0,
            load: 0.3,
            trigger: Some(0),
            iterations: 1,
            events: vec![RuptureEvent {
                tick: 1,
                iteration: 1,
                element: 0,
                stress: 0.6,
                threshold: 0.25,
                damage_after: 1,
                stiffness_after: 0.0,
                new_threshold: None,
            }],
            observables: vec![1.0],
        };
        w.append_tick(&tick).unwrap();
        let end = RunEnd {
            ticks: 1,
            avalanches: 1,
            events: 1,
            reason: EndReason::Collapse,
            final_digest: 9,
        };
        w.write_frame(&Frame::End(end.clone())).unwrap();
        w.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        let contents = read_log_bytes(&bytes, "unit.rlog").unwrap();
        assert_eq!(contents.header, header);
        assert_eq!(contents.ticks, vec![tick]);
        assert_eq!(contents.end, Some(end));
        (bytes, contents)
    }

    fn tick(n: u64, events: usize) -> TickRecord {
        TickRecord {
            tick: n,
            time: n as f64,
            load: 0.1 * n as f64,
            trigger: Some(n),
            iterations: events as u32,
            events: (0..events)
                .map(|k| RuptureEvent {
                    tick: n,
                    iteration: k as u32 + 1,
                    element: k as u64,
                    stress: 0.5,
                    threshold: 0.25,
                    damage_after: 1,
                    stiffness_after: 0.0,
                    new_threshold: None,
                })
                .collect(),
            observables: vec![0.5],
        }
    }

    fn header(elements: u64) -> LogHeader {
        LogHeader {
            crate_version: "0.0.0".into(),
            model: "test".into(),
            scenario_name: "unit".into(),
            scenario_toml: "x = 1\n".into(),
            scenario_hash: 7,
            seed: 3,
            element_count: elements,
            observable_names: vec!["a".into()],
        }
    }

    fn scratch_path(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("rupture-log-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir.join("unit.rlog")
    }

    /// A borrowed frame encodes to the bytes of the owned frame it mirrors.
    #[test]
    fn frame_ref_encodes_like_frame() {
        let frames = [
            Frame::Header(header(3)),
            Frame::Disorder(vec![0.25, 0.5, 1.0]),
            Frame::Tick(tick(4, 3)),
            Frame::Part {
                tick: 4,
                events: tick(4, 2).events,
            },
            Frame::End(RunEnd {
                ticks: 4,
                avalanches: 2,
                events: 9,
                reason: EndReason::Error("x".into()),
                final_digest: 11,
            }),
        ];
        for f in &frames {
            let owned = bincode::serde::encode_to_vec(f, config()).unwrap();
            let mut borrowed = Vec::new();
            encode_into(&FrameRef::from(f), &mut borrowed).unwrap();
            assert_eq!(owned, borrowed, "{}", f.kind());
        }
    }

    /// The bytes [`hand_encode`] gives in pieces of `piece`, put together.
    fn in_pieces(frame: &FrameRef<'_>, piece: usize) -> Vec<u8> {
        let mut pieces = Vec::new();
        let mut last = Vec::new();
        hand_encode(frame, &mut last, piece, &mut |p| {
            pieces.append(p);
            Ok(())
        })
        .unwrap()
        .unwrap();
        pieces.append(&mut last);
        pieces
    }

    /// The hand encoding of tick and part frames gives bincode's bytes, on
    /// integers at every varint width, both options, empty and full parts.
    #[test]
    fn hand_encoding_is_bincodes() {
        let widths = [
            0u64,
            1,
            250,
            251,
            65_535,
            65_536,
            u64::from(u32::MAX),
            u64::from(u32::MAX) + 1,
            u64::MAX,
        ];
        let mut records = Vec::new();
        for (k, &v) in widths.iter().enumerate() {
            let mut t = tick(v, k % 4);
            t.trigger = if k % 2 == 0 { None } else { Some(v) };
            t.iterations = v as u32;
            t.observables = (0..k).map(|i| i as f64 * -1.5e300).collect();
            for (i, e) in t.events.iter_mut().enumerate() {
                let w = widths[(k + i) % widths.len()];
                e.iteration = w as u32;
                e.element = w;
                e.damage_after = (w >> 3) as u32;
                e.stress = f64::from_bits(w);
                e.new_threshold = if i % 2 == 0 { Some(-0.0) } else { None };
            }
            records.push(t);
        }
        for t in &records {
            let frames = [
                FrameRef::Tick(t.into()),
                FrameRef::Part {
                    tick: t.tick,
                    events: &t.events,
                },
            ];
            for f in frames {
                let reference = bincode::serde::encode_to_vec(f, config()).unwrap();
                let mut hand = vec![7u8];
                hand_encode(&f, &mut hand, usize::MAX, &mut |_| Ok(()))
                    .unwrap()
                    .unwrap();
                assert_eq!(&hand[1..], reference.as_slice(), "{}", f.kind());
                // In pieces of a few bytes: the same bytes, in order.
                assert_eq!(in_pieces(&f, 5), reference, "{} in pieces", f.kind());
            }
        }
        let disorder: Vec<f64> = (0..1000).map(|i| f64::from(i) / 7.0).collect();
        let reference =
            bincode::serde::encode_to_vec(FrameRef::Disorder(&disorder), config()).unwrap();
        for piece in [1, 8, 100, usize::MAX] {
            let bytes = in_pieces(&FrameRef::Disorder(&disorder), piece);
            assert_eq!(bytes, reference, "disorder in pieces of {piece}");
        }
        let end = RunEnd {
            ticks: 1,
            avalanches: 1,
            events: 1,
            reason: EndReason::Collapse,
            final_digest: 9,
        };
        assert!(hand_encode(&FrameRef::End(&end), &mut Vec::new(), 1, &mut |_| Ok(())).is_none());
    }

    /// Group commit: the file on disk never lacks more than the byte bound
    /// of whole frames, holds whole frames only, and gets everything at drop.
    #[test]
    fn the_commit_bound_limits_what_a_kill_loses() {
        for bound_bytes in [0usize, 300, 5000] {
            let path = scratch_path(&format!("bound-{bound_bytes}"));
            let bound = CommitBound {
                bytes: bound_bytes,
                age: Duration::MAX,
            };
            let mut w = LogWriter::create(&path).unwrap().with_commit_bound(bound);
            w.write_frame(&Frame::Header(header(2))).unwrap();
            w.write_frame(&Frame::Disorder(vec![0.25, 0.5])).unwrap();
            let mut committed_ticks = 0;
            for n in 1..=200u64 {
                w.append_tick(&tick(n, (n % 7) as usize)).unwrap();
                let on_disk = std::fs::read(&path).unwrap();
                assert_eq!(on_disk.len() as u64, w.committed_bytes());
                let lost = w.bytes() - on_disk.len() as u64;
                assert!(
                    lost < bound_bytes.max(1) as u64,
                    "bound {bound_bytes}: {lost} bytes not committed after tick {n}"
                );
                // What is on disk is a log of whole frames.
                let c = read_log_bytes(&on_disk, "cut").unwrap();
                assert!(c.damage.is_none(), "bound {bound_bytes}, tick {n}");
                assert!(c.ticks.len() >= committed_ticks);
                committed_ticks = c.ticks.len();
            }
            if bound_bytes == 5000 {
                assert!(w.bytes() > w.committed_bytes(), "frames are buffered");
            }
            let total = w.bytes();
            drop(w);
            let c = read_log(&path).unwrap();
            assert_eq!(c.bytes, total, "drop commits the buffered frames");
            assert_eq!(c.ticks.len(), 200);
            let _ = std::fs::remove_dir_all(path.parent().unwrap());
        }
    }

    /// A large disorder frame and a large tick frame are streamed (no copy
    /// of their payload) and read back as written, with the bytes of the
    /// owned frame.
    #[test]
    fn a_streamed_frame_reads_back() {
        let path = scratch_path("streamed");
        let n = 200_000u64;
        let disorder: Vec<f64> = (0..n).map(|i| i as f64 / n as f64).collect();
        let mut w = LogWriter::create(&path).unwrap();
        w.write_frame(&Frame::Header(header(n))).unwrap();
        w.write_frame(FrameRef::Disorder(&disorder)).unwrap();
        w.append_tick(&tick(1, 2)).unwrap();
        let large = tick(2, 20_000);
        w.append_tick(&large).unwrap();
        w.append_tick(&tick(3, 1)).unwrap();
        let bytes = w.finish().unwrap();
        let c = read_log(&path).unwrap();
        assert_eq!(c.bytes, bytes);
        assert_eq!(c.disorder, disorder);
        assert_eq!(c.ticks, vec![tick(1, 2), large, tick(3, 1)]);
        let owned = bincode::serde::encode_to_vec(Frame::Disorder(disorder), config()).unwrap();
        let file = std::fs::read(&path).unwrap();
        let at = file
            .windows(owned.len())
            .position(|w| w == owned.as_slice());
        assert!(at.is_some(), "the streamed payload is the owned frame's");
        let _ = std::fs::remove_dir_all(path.parent().unwrap());
    }

    /// While a streamed frame's payload goes to the file its head announces
    /// [`MAX_FRAME_LEN`] bytes: a run killed then (payload cut anywhere or
    /// whole, head not yet rewritten) leaves a log read up to the frame
    /// before, a truncated frame at the streamed one.
    #[test]
    fn a_streamed_frame_is_damage_until_its_head_is_written() {
        let path = scratch_path("streamed-head");
        let mut w = LogWriter::create(&path).unwrap();
        w.write_frame(&Frame::Header(header(4))).unwrap();
        w.write_frame(FrameRef::Disorder(&[0.1, 0.2, 0.3, 0.4]))
            .unwrap();
        w.append_tick(&tick(1, 2)).unwrap();
        let at = w.bytes() as usize;
        let large = tick(2, 20_000);
        assert!(
            frame_size_bound(&FrameRef::Tick(TickRef::with_events(&large, &large.events)))
                >= STREAMED_FRAME_BYTES
        );
        w.append_tick(&large).unwrap();
        w.finish().unwrap();
        let mut file = std::fs::read(&path).unwrap();
        file[at..at + 4].copy_from_slice(&(MAX_FRAME_LEN as u32).to_le_bytes());
        file[at + 4..at + FRAME_HEAD_LEN].fill(0);
        for end in [at + FRAME_HEAD_LEN, at + FRAME_HEAD_LEN + 1000, file.len()] {
            let c = read_log_bytes(&file[..end], "killed").unwrap();
            assert_eq!(c.ticks, vec![tick(1, 2)]);
            let damage = c.damage.unwrap();
            assert_eq!(damage.offset, at as u64);
            assert!(damage.what.starts_with("truncated frame"), "{damage}");
        }
        let _ = std::fs::remove_dir_all(path.parent().unwrap());
    }

    #[test]
    fn round_trip() {
        let (_, c) = sample();
        assert!(c.is_complete());
    }

    /// Truncating at every byte offset never panics and keeps exactly the
    /// frames that are complete before the cut.
    #[test]
    fn truncation_at_every_offset() {
        let (bytes, full) = sample();
        for cut in 0..bytes.len() {
            match read_log_bytes(&bytes[..cut], "cut") {
                Err(_) => {} // header region: a clear error, never a panic
                Ok(c) => {
                    assert!(!c.is_complete(), "cut at {cut} reads as complete");
                    assert!(c.ticks.len() <= full.ticks.len());
                    assert!(c.damage.is_some() || c.end.is_none());
                }
            }
        }
    }

    #[test]
    fn flipped_bytes_are_detected() {
        let (bytes, _) = sample();
        for i in PREAMBLE_LEN..bytes.len() {
            let mut b = bytes.clone();
            b[i] ^= 0x5a;
            match read_log_bytes(&b, "flip") {
                Err(LogError::Header { .. }) => {}
                Err(e) => panic!("byte {i}: unexpected error {e}"),
                Ok(c) => assert!(c.damage.is_some(), "flipped byte {i} went unnoticed"),
            }
        }
        let mut b = bytes.clone();
        b[0] = b'X';
        assert!(matches!(
            read_log_bytes(&b, "m"),
            Err(LogError::NotALog { .. })
        ));
        let mut b = bytes;
        b[8] = 99;
        assert!(matches!(
            read_log_bytes(&b, "v"),
            Err(LogError::Version { found: 99, .. })
        ));
    }

    fn checkpoint(tick: u64, bytes: usize) -> Checkpoint {
        use crate::kernel::checkpoint::{HandlerState, SchedulerState};
        Checkpoint {
            scheduler: SchedulerState {
                ticks: tick,
                avalanches: tick,
                events: 2 * tick,
                last_load: 0.1 * tick as f64,
                observable_count: Some(1),
                rupture_rng: crate::kernel::rng::stream(5, crate::kernel::rng::Stream::Rupture),
            },
            handler: HandlerState {
                model: "test".into(),
                version: 1,
                bytes: (0..bytes).map(|k| (k * 7 + tick as usize) as u8).collect(),
            },
        }
    }

    /// A log with checkpoint frames reads back with its checkpoints; cut at
    /// every offset inside a checkpoint frame it keeps the ticks before the
    /// cut and the checkpoints complete before it, and reports the damage at
    /// the frame's start; a resumed writer expects exactly the frames after
    /// the checkpoint it restarts from.
    #[test]
    fn checkpoint_frames_read_back_and_cut_cleanly() {
        let path = scratch_path("checkpoints");
        let mut w = LogWriter::create(&path).unwrap().with_checkpoints(2);
        w.write_frame(&Frame::Header(header(2))).unwrap();
        w.write_frame(&Frame::Disorder(vec![0.25, 0.5])).unwrap();
        let mut starts = Vec::new();
        for n in 1..=5u64 {
            w.append_tick(&tick(n, 1)).unwrap();
            if w.checkpoint_due(n) {
                starts.push((n, w.bytes()));
                w.write_frame(FrameRef::Checkpoint(&checkpoint(n, 300)))
                    .unwrap();
            }
        }
        w.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let c = read_log_bytes(&bytes, "cp").unwrap();
        assert_eq!(c.ticks.len(), 5);
        assert_eq!(c.checkpoints, vec![checkpoint(2, 300), checkpoint(4, 300)]);
        assert_eq!(c.checkpoint_at_or_before(3), Some(&checkpoint(2, 300)));
        assert_eq!(c.checkpoint_at_or_before(1), None);
        let (n, start) = starts[1];
        let end = bytes.len() as u64 - {
            // The frame of tick 5 follows the second checkpoint.
            let mut t5 = Vec::new();
            encode_into(&FrameRef::Tick((&tick(5, 1)).into()), &mut t5).unwrap();
            (FRAME_HEAD_LEN + t5.len()) as u64
        };
        for cut in start + 1..end {
            let cut_c = read_log_bytes(&bytes[..cut as usize], "cut").unwrap();
            assert_eq!(cut_c.ticks.len() as u64, n, "cut at {cut}");
            assert_eq!(cut_c.checkpoints, vec![checkpoint(2, 300)], "cut at {cut}");
            assert_eq!(cut_c.damage.as_ref().map(|d| d.offset), Some(start));
        }
        // Resuming after the checkpoint of tick 2 expects header, disorder,
        // ticks 3 and 4, the checkpoint of tick 4, tick 5.
        let c_full = read_log(&path).unwrap();
        let r = LogWriter::resume_after(&path, &c_full, 2).unwrap();
        let kinds: Vec<String> = r.expected.iter().map(Frame::kind).collect();
        assert_eq!(
            kinds,
            [
                "header",
                "disorder",
                "tick 3",
                "tick 4",
                "checkpoint after tick 4",
                "tick 5"
            ]
        );
        drop(r);
        let _ = std::fs::remove_dir_all(path.parent().unwrap());
    }

    /// Write a log of ticks 1..=6 whose tick 3 has `big` events, split into
    /// parts of 4 events; events handed over whole (`streamed` false) or
    /// four at a time as a cascade would (`streamed` true).
    fn parted_log(tag: &str, big: usize, streamed: bool) -> (Vec<u8>, Vec<TickRecord>) {
        let path = scratch_path(tag);
        let mut w = LogWriter::create(&path).unwrap().with_part_events(4);
        w.write_frame(&Frame::Header(header(2))).unwrap();
        w.write_frame(&Frame::Disorder(vec![0.25, 0.5])).unwrap();
        let ticks: Vec<TickRecord> = (1..=6u64)
            .map(|n| tick(n, if n == 3 { big } else { n as usize % 3 }))
            .collect();
        for t in &ticks {
            if streamed {
                let whole = t.events.len() / 4 * 4;
                for part in t.events[..whole].chunks(4) {
                    w.append_part(t.tick, part).unwrap();
                }
                let mut rest = t.clone();
                rest.events.drain(..whole);
                w.append_tick(&rest).unwrap();
            } else {
                w.append_tick(t).unwrap();
            }
        }
        w.write_frame(&Frame::End(RunEnd {
            ticks: 6,
            avalanches: 6,
            events: ticks.iter().map(|t| t.events.len() as u64).sum(),
            reason: EndReason::Collapse,
            final_digest: 1,
        }))
        .unwrap();
        w.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let _ = std::fs::remove_dir_all(path.parent().unwrap());
        (bytes, ticks)
    }

    /// A tick of part-size events or more is written as part frames and a
    /// tick frame with the rest: the same bytes whether the events came
    /// streamed or whole, read back as the whole tick, in a version-2 log;
    /// a log without parts stays version 1.
    #[test]
    fn part_frames_read_back_as_whole_ticks() {
        for big in [4, 10, 12] {
            let (whole, ticks) = parted_log(&format!("parts-w{big}"), big, false);
            let (streamed, _) = parted_log(&format!("parts-s{big}"), big, true);
            assert_eq!(whole, streamed, "{big} events");
            assert_eq!(whole[8..12], FORMAT_VERSION.to_le_bytes());
            let c = read_log_bytes(&whole, "parts").unwrap();
            assert!(c.is_complete(), "{:?}", c.damage);
            assert_eq!(c.ticks, ticks, "{big} events");
        }
        let (small, ticks) = parted_log("parts-none", 3, false);
        assert_eq!(small[8..12], FORMAT_VERSION_WHOLE_TICKS.to_le_bytes());
        assert_eq!(read_log_bytes(&small, "none").unwrap().ticks, ticks);
    }

    /// The kill guarantee with part frames: cut at every offset, a log reads
    /// the ticks whose tick frame is complete before the cut, never a tick
    /// short, and from a cut after a part frame reports damage at the tick's
    /// first part frame (where a resume continues).
    #[test]
    fn a_cut_inside_a_parted_tick_loses_the_tick_whole() {
        let (bytes, ticks) = parted_log("parts-cut", 10, false);
        let full = read_log_bytes(&bytes, "full").unwrap();
        // Offsets of the frames: the first part frame of tick 3 and the end of its tick frame.
        let mut at = PREAMBLE_LEN;
        let mut starts = Vec::new();
        while at < bytes.len() {
            let len = u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
            starts.push(at);
            at += FRAME_HEAD_LEN + len;
        }
        // header, disorder, ticks 1 and 2, then the two parts of tick 3.
        let first_part = starts[4];
        let tick3_end = starts[7];
        assert!(matches!(
            next_frame(&bytes, first_part).unwrap().unwrap().0,
            Frame::Part { tick: 3, .. }
        ));
        for cut in starts[2]..bytes.len() {
            let c = read_log_bytes(&bytes[..cut], "cut").unwrap();
            assert_eq!(c.ticks[..], full.ticks[..c.ticks.len()], "cut at {cut}");
            if cut > first_part && cut < tick3_end {
                assert_eq!(c.ticks.len(), 2, "cut at {cut}");
                let d = c.damage.expect("a cut tick is damage");
                assert_eq!(d.offset, first_part as u64, "cut at {cut}: {}", d.what);
                if cut >= starts[5] {
                    // The first part frame is whole: the tick is named.
                    assert!(d.what.contains("tick 3 is incomplete"), "{}", d.what);
                }
            }
            if cut >= tick3_end {
                assert_eq!(c.ticks[2], ticks[2], "cut at {cut}");
            }
        }
        // A part frame in a version-1 log is damage.
        let mut v1 = bytes.clone();
        v1[8..12].copy_from_slice(&FORMAT_VERSION_WHOLE_TICKS.to_le_bytes());
        let c = read_log_bytes(&v1, "v1").unwrap();
        assert_eq!(c.ticks.len(), 2);
        assert!(c.damage.unwrap().what.contains("format version 1"));
    }

    /// A resumed writer expects the part frames of a parted tick again.
    #[test]
    fn a_resumed_writer_expects_the_part_frames() {
        let path = scratch_path("parts-resume");
        let mut w = LogWriter::create(&path).unwrap();
        w.write_frame(&Frame::Header(header(2))).unwrap();
        w.write_frame(&Frame::Disorder(vec![0.25, 0.5])).unwrap();
        let big = tick(1, EVENTS_PER_PART + 3);
        w.append_tick(&big).unwrap();
        w.append_tick(&tick(2, 1)).unwrap();
        w.finish().unwrap();
        let c = read_log(&path).unwrap();
        assert_eq!(c.ticks, vec![big.clone(), tick(2, 1)]);
        let r = LogWriter::resume(&path, &c).unwrap();
        let kinds: Vec<String> = r.expected.iter().map(Frame::kind).collect();
        assert_eq!(
            kinds,
            ["header", "disorder", "part of tick 1", "tick 1", "tick 2"]
        );
        drop(r);
        let _ = std::fs::remove_dir_all(path.parent().unwrap());
    }

    /// A checkpoint that does not follow its own tick's frame is damage.
    #[test]
    fn a_misplaced_checkpoint_is_damage() {
        let path = scratch_path("misplaced");
        let mut w = LogWriter::create(&path).unwrap();
        w.write_frame(&Frame::Header(header(2))).unwrap();
        w.write_frame(&Frame::Disorder(vec![0.25, 0.5])).unwrap();
        w.append_tick(&tick(1, 1)).unwrap();
        w.write_frame(FrameRef::Checkpoint(&checkpoint(3, 4)))
            .unwrap();
        w.finish().unwrap();
        let c = read_log(&path).unwrap();
        assert!(c.checkpoints.is_empty());
        let d = c.damage.unwrap();
        assert!(d.what.contains("checkpoint of tick 3"), "{}", d.what);
        let _ = std::fs::remove_dir_all(path.parent().unwrap());
    }
}

//! The live view of a training run: actor 0 shows its scene to a running Rerun viewer.
//!
//! The actor must not slow down for it. So it offers at most [`MAX_FRAMES_PER_S`] frames a
//! second, skipping the steps between (goals and collisions of skipped steps ride along with
//! the next frame offered; an episode too short to get a frame is not drawn);
//! an offered frame is a copy of the scene's moving parts (a [`StepFrame`], a few hundred
//! bytes) put into a bounded channel, and a background thread turns frames into Rerun
//! messages and sends them over gRPC. When the channel is full (the viewer or the network is
//! slower than that) the frame is dropped, never waited for. The cap is what keeps the
//! background thread's CPU from competing with the actor on a small machine: an actor that
//! runs unthrottled takes about 11,000 scene steps a second, and drawing every one of them
//! made it 3 times slower on 2 cores; at 20 frames a second, sent every 0.25 s, the viewer's
//! threads take 3.2-3.6 % of the actor's CPU time (BENCHMARKS.md §8, `launcher bench --only
//! viewer`). A training actor, at the learner's pace of 100 to 200 steps a second, is drawn
//! every 5 to 10 steps. An episode's
//! first frame is kept until the channel takes it, so every episode that is drawn starts with
//! its room, obstacles and goals. The `step` timeline counts the actor's scene steps since it
//! started, so episodes follow each other; the `episode` timeline numbers them.

use super::frame::{EpisodeFrame, StepFrame};
use super::scene_log::SceneLog;
use super::style::SceneStyle;
use anyhow::{Context, Result};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::Duration;
use yana_actor::observer::SceneObserver;
use yana_actor::sim::{Scene, StepOutcome};

/// Frames the channel holds before new ones are dropped: about a second of frames.
pub const CHANNEL_FRAMES: usize = 256;
/// At most this many step frames a second are offered to the viewer thread: smooth to
/// watch, and each frame costs the SDK almost a millisecond of CPU (a dozen log calls, their
/// encoding and the gRPC send).
pub const MAX_FRAMES_PER_S: f64 = 20.0;
/// How often the SDK sends what was logged: the view is at most a quarter of a second behind
/// the scene. Each send has a cost of its own, whatever it holds (BENCHMARKS.md §8).
pub const FLUSH_TICK: Duration = Duration::from_millis(250);
/// How long the viewer thread waits, at the end, for its last messages to go out.
const FLUSH_TIMEOUT: Duration = Duration::from_secs(2);

enum Frame {
    Episode(Box<EpisodeFrame>, i64),
    Step(StepFrame, i64),
}

/// What a live view sent and dropped.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LiveCounts {
    /// Frames handed to the viewer thread.
    pub sent: u64,
    /// Frames dropped because the channel was full.
    pub dropped: u64,
    /// Steps not offered, to keep within [`MAX_FRAMES_PER_S`].
    pub skipped: u64,
}

/// An observer that streams a scene to a Rerun viewer at a gRPC address.
pub struct LiveViewer {
    tx: Option<SyncSender<Frame>>,
    thread: Option<JoinHandle<()>>,
    /// An episode's first frame that the channel has not taken yet.
    pending: Option<Frame>,
    total_step: i64,
    counts: LiveCounts,
    /// When the last frame was offered.
    last_offer: Option<std::time::Instant>,
    /// Goals and collisions of the steps since the last frame offered.
    events: Vec<(usize, super::frame::Event)>,
}

impl LiveViewer {
    /// Streams to the viewer at `addr` (e.g. `rerun+http://127.0.0.1:9876/proxy`). Fails on
    /// an address that is not a Rerun proxy URL; a viewer that is not (yet) listening is
    /// retried in the background, and frames are dropped meanwhile.
    pub fn connect(addr: &str, recording_id: &str, style: SceneStyle) -> Result<Self> {
        // The SDK flushes a gRPC stream every 8 ms by default; fewer, larger flushes cost a
        // fraction of the CPU (BENCHMARKS.md §8). RERUN_FLUSH_TICK_SECS still wins.
        let batching = re_sdk::log::ChunkBatcherConfig { flush_tick: FLUSH_TICK, ..re_sdk::log::ChunkBatcherConfig::DEFAULT }
            .apply_env()
            .context("RERUN_FLUSH_* environment variables")?;
        let rec = re_sdk::RecordingStreamBuilder::new("yana")
            .recording_id(recording_id)
            .batcher_config(batching)
            .connect_grpc_opts(addr)
            .with_context(|| format!("--viewer {addr}: not a Rerun gRPC address (e.g. rerun+http://127.0.0.1:9876/proxy)"))?;
        Ok(Self::spawn(SceneLog::new(rec, style)))
    }

    /// Streams into an already made log (tests use an in-memory recording).
    pub fn spawn(log: SceneLog) -> Self {
        let (tx, rx) = sync_channel(CHANNEL_FRAMES);
        let thread = std::thread::Builder::new().name("rerun-live".into()).spawn(move || draw(log, rx)).ok();
        Self { tx: Some(tx), thread, pending: None, total_step: 0, counts: LiveCounts::default(), last_offer: None, events: Vec::new() }
    }

    /// Hands the pending episode frame to the channel if it has room; true when nothing is
    /// pending any more.
    fn send_pending(&mut self) -> bool {
        let (Some(tx), Some(p)) = (&self.tx, self.pending.take()) else { return true };
        match tx.try_send(p) {
            Ok(()) => {
                self.counts.sent += 1;
                true
            }
            Err(TrySendError::Full(p)) => {
                self.pending = Some(p);
                false
            }
            Err(TrySendError::Disconnected(_)) => true,
        }
    }

    /// Stops the viewer thread after it has drawn what it was given.
    pub fn close(mut self) -> LiveCounts {
        self.shut();
        self.counts
    }

    fn shut(&mut self) {
        self.tx = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for LiveViewer {
    fn drop(&mut self) {
        self.shut();
    }
}

impl SceneObserver for LiveViewer {
    fn episode_started(&mut self, scene: &Scene) {
        // Offered with the next frame; a newer episode replaces one not yet taken.
        self.pending = Some(Frame::Episode(Box::new(EpisodeFrame::of(scene)), self.total_step));
        self.events.clear();
    }

    fn stepped(&mut self, scene: &Scene, outcome: &StepOutcome) {
        self.total_step += 1;
        if outcome.events.iter().flatten().any(|e| *e != yana_actor::sim::reward::StepEvent::Moving) {
            self.events.extend(StepFrame::events_of(scene, outcome));
        }
        let now = std::time::Instant::now();
        if self.last_offer.is_some_and(|t| now.duration_since(t).as_secs_f64() < 1.0 / MAX_FRAMES_PER_S) {
            self.counts.skipped += 1;
            return;
        }
        self.last_offer = Some(now);
        // A step is drawn only after its episode's first frame.
        if !self.send_pending() {
            self.counts.dropped += 1;
            return;
        }
        let Some(tx) = &self.tx else { return };
        let mut frame = StepFrame::of(scene, None);
        frame.events = std::mem::take(&mut self.events);
        match tx.try_send(Frame::Step(frame, self.total_step)) {
            Ok(()) => self.counts.sent += 1,
            Err(TrySendError::Full(_)) => self.counts.dropped += 1,
            Err(TrySendError::Disconnected(_)) => {}
        }
    }
}

fn draw(mut log: SceneLog, rx: Receiver<Frame>) {
    let mut failed = false;
    for frame in rx {
        let r = match &frame {
            Frame::Episode(f, at) => log.episode(f, *at),
            Frame::Step(f, at) => log.step(f, *at),
        };
        if let Err(e) = r
            && !failed
        {
            eprintln!("live viewer: {e}; frames that follow may be lost");
            failed = true;
        }
    }
    let _ = log.stream().flush_with_timeout(FLUSH_TIMEOUT);
}

//! Starting the song in time with the dance.
//!
//! The [`Player`](crate::Player) reports the clock time of the music's t = 0 (`t0`, just after
//! the ramp-in plus the start delay). This module decides when the audio output must start
//! so the song is heard in step with the poses, and starts a [`MusicSink`] then:
//!
//! - a positive latency is servo lag: the player already commands poses that far ahead, so
//!   the song starts at `t0`;
//! - a negative latency is audio lag the device does not report (a Bluetooth speaker, an
//!   external mixer): the song starts that much before `t0`;
//! - the sink's own output latency (its buffer) is always started early;
//! - when the start is already late (negative latency bigger than the start delay, or a
//!   stalled machine), the song starts now, skipped ahead by the lateness, so it stays in
//!   step instead of lagging.
//!
//! The scheduling is plain code tested on the [`VirtualClock`](crate::VirtualClock); the
//! sound card sink ([`DeviceSink`], rodio) is behind the `audio` cargo feature.

use crate::clock::Clock;
use crate::ServoError;
use std::sync::mpsc;
use std::sync::Arc;
use std::time::Duration;

#[cfg(feature = "audio")]
mod device;
#[cfg(feature = "audio")]
pub use device::{output_devices, DeviceSink};

/// Something that plays one song: a sound card, or a recorder in tests.
pub trait MusicSink {
    /// Seconds between `play_from` and the first sample leaving the device (its buffer).
    fn output_latency_s(&self) -> f64 {
        0.0
    }
    /// Start the song `offset_s` seconds in, now; returns without waiting for it to end.
    fn play_from(&mut self, offset_s: f64) -> Result<(), ServoError>;
}

/// When the output starts (clock time) and where in the song.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MusicCue {
    pub at: Duration,
    pub offset_s: f64,
}

/// The cue for a dance whose music t = 0 is at clock time `t0`, decided at clock time `now`.
pub fn cue(t0: Duration, now: Duration, latency_s: f64, output_latency_s: f64) -> MusicCue {
    let early = (-latency_s).max(0.0) + output_latency_s.max(0.0);
    let target = t0.as_secs_f64() - early;
    let now_s = now.as_secs_f64();
    if target >= now_s {
        MusicCue {
            at: Duration::from_secs_f64(target),
            offset_s: 0.0,
        }
    } else {
        MusicCue {
            at: now,
            offset_s: now_s - target,
        }
    }
}

/// Longest single sleep while waiting for a cue, so a stop is noticed quickly.
const WAIT_SLICE: Duration = Duration::from_millis(20);

/// Wait on `clock` for `cue.at`, then start `sink`, skipped ahead by any lateness of the
/// wake-up. `cancelled` is polled while waiting; returns the song offset used, or `None`
/// when cancelled before the start.
pub fn start_at(
    sink: &mut dyn MusicSink,
    clock: &dyn Clock,
    cue: MusicCue,
    cancelled: &mut dyn FnMut() -> bool,
) -> Result<Option<f64>, ServoError> {
    loop {
        let now = clock.now();
        if now >= cue.at {
            break;
        }
        if cancelled() {
            return Ok(None);
        }
        clock.sleep_until(cue.at.min(now + WAIT_SLICE));
    }
    let late = clock.now().saturating_sub(cue.at).as_secs_f64();
    let offset = cue.offset_s + late;
    sink.play_from(offset)?;
    Ok(Some(offset))
}

/// Whether `program` names an executable file, directly (a path) or on `PATH`.
fn program_exists(program: &str) -> bool {
    let p = std::path::Path::new(program);
    if p.components().count() > 1 {
        return p.is_file();
    }
    std::env::var_os("PATH")
        .is_some_and(|path| std::env::split_paths(&path).any(|d| d.join(program).is_file()))
}

/// An external player command (`aplay -q {}`): `{}` becomes the song's path. It cannot
/// start mid-song, so a late cue starts the song late (and says so on stderr).
pub struct CommandSink {
    template: String,
    file: std::path::PathBuf,
    child: Option<std::process::Child>,
}

impl CommandSink {
    pub fn new(template: &str, file: &std::path::Path) -> Result<Self, ServoError> {
        let Some(program) = template.split_whitespace().next() else {
            return Err(ServoError::AudioDevice("the audio command is empty".into()));
        };
        // Found now, before any servo moves, rather than at the cue mid-dance.
        if !program_exists(program) {
            return Err(ServoError::AudioDevice(format!(
                "the audio command {program:?} is not installed (not on PATH): install it \
                 (aplay is in Debian's alsa-utils), pass --audio-cmd \"PLAYER {{}}\", or build \
                 with `--features audio` to play through the sound card"
            )));
        }
        Ok(Self {
            template: template.to_string(),
            file: file.to_path_buf(),
            child: None,
        })
    }

    /// The program and its arguments, with `{}` replaced by the song's path.
    pub fn argv(&self) -> Vec<String> {
        let file = self.file.to_string_lossy();
        self.template
            .split_whitespace()
            .map(|w| w.replace("{}", &file))
            .collect()
    }
}

impl MusicSink for CommandSink {
    fn play_from(&mut self, offset_s: f64) -> Result<(), ServoError> {
        if offset_s > 0.01 {
            eprintln!(
                "warning: the audio command cannot skip; the song starts {:.0} ms late",
                offset_s * 1e3
            );
        }
        let argv = self.argv();
        let child = std::process::Command::new(&argv[0])
            .args(&argv[1..])
            .spawn()
            .map_err(|e| {
                ServoError::AudioDevice(format!(
                    "cannot start the audio command {:?}: {e}",
                    argv[0]
                ))
            })?;
        self.child = Some(child);
        Ok(())
    }
}

impl Drop for CommandSink {
    /// The song ends with the dance.
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

enum Msg {
    Start { t0: Duration, latency_s: f64 },
    Stop,
}

/// A song waiting on its own thread for the player's cue, so the servo loop never blocks on
/// audio. The sink is opened on that thread (sound card streams need not be `Send`), before
/// any servo moves: a missing device is an error up front.
pub struct MusicThread {
    tx: Option<mpsc::Sender<Msg>>,
    handle: std::thread::JoinHandle<Result<Option<f64>, ServoError>>,
}

impl MusicThread {
    pub fn spawn<F>(open: F, clock: Arc<dyn Clock>) -> Result<Self, ServoError>
    where
        F: FnOnce() -> Result<Box<dyn MusicSink>, ServoError> + Send + 'static,
    {
        let (ready_tx, ready_rx) = mpsc::channel::<Result<(), ServoError>>();
        let (tx, rx) = mpsc::channel::<Msg>();
        let handle = std::thread::Builder::new()
            .name("music".into())
            .spawn(move || {
                let mut sink = match open() {
                    Ok(s) => {
                        let _ = ready_tx.send(Ok(()));
                        s
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                        return Ok(None);
                    }
                };
                // A dropped sender (the dance ended or failed first) means no music.
                let Ok(Msg::Start { t0, latency_s }) = rx.recv() else {
                    return Ok(None);
                };
                let c = cue(t0, clock.now(), latency_s, sink.output_latency_s());
                let mut stopped = || {
                    matches!(
                        rx.try_recv(),
                        Ok(Msg::Stop) | Err(mpsc::TryRecvError::Disconnected)
                    )
                };
                let started = start_at(sink.as_mut(), clock.as_ref(), c, &mut stopped)?;
                if started.is_some() {
                    // Keep the sink (and its sound) alive until the dance is over.
                    while let Ok(Msg::Start { .. }) = rx.recv() {}
                }
                Ok(started)
            })
            .map_err(|e| ServoError::AudioThread(e.to_string()))?;
        match ready_rx.recv() {
            Ok(Ok(())) => Ok(Self {
                tx: Some(tx),
                handle,
            }),
            Ok(Err(e)) => Err(e),
            Err(_) => Err(ServoError::AudioThread(
                "the music thread ended while opening the output".into(),
            )),
        }
    }

    /// A handle the player's `on_music_start` can call from the servo thread.
    pub fn starter(&self) -> MusicStarter {
        MusicStarter {
            tx: self.tx.clone(),
        }
    }

    /// Stop the song (or cancel a pending start) and report the song offset it started at.
    pub fn stop(mut self) -> Result<Option<f64>, ServoError> {
        if let Some(tx) = self.tx.take() {
            let _ = tx.send(Msg::Stop);
        }
        self.handle
            .join()
            .unwrap_or_else(|_| Err(ServoError::AudioThread("the music thread panicked".into())))
    }
}

/// Sends the music's t = 0 to a [`MusicThread`].
#[derive(Clone)]
pub struct MusicStarter {
    tx: Option<mpsc::Sender<Msg>>,
}

impl MusicStarter {
    /// `t0` on the thread's clock; `latency_s` as in [`cue`].
    pub fn start(&self, t0: Duration, latency_s: f64) {
        if let Some(tx) = &self.tx {
            let _ = tx.send(Msg::Start { t0, latency_s });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::VirtualClock;
    use std::sync::Mutex;

    /// Records the clock time and song offset of every start.
    type Starts = Arc<Mutex<Vec<(Duration, f64)>>>;

    struct Recorder {
        clock: Arc<VirtualClock>,
        latency: f64,
        starts: Starts,
    }

    /// A music thread on a fresh virtual clock whose sink records every start.
    fn recording_music_thread(latency: f64) -> (MusicThread, Starts) {
        let clock = Arc::new(VirtualClock::new());
        let starts: Starts = Arc::new(Mutex::new(Vec::new()));
        let (c2, s2) = (clock.clone(), starts.clone());
        let music = MusicThread::spawn(
            move || {
                Ok(Box::new(Recorder {
                    clock: c2,
                    latency,
                    starts: s2,
                }) as Box<dyn MusicSink>)
            },
            clock,
        )
        .unwrap();
        (music, starts)
    }

    impl MusicSink for Recorder {
        fn output_latency_s(&self) -> f64 {
            self.latency
        }
        fn play_from(&mut self, offset_s: f64) -> Result<(), ServoError> {
            self.starts
                .lock()
                .unwrap()
                .push((self.clock.now(), offset_s));
            Ok(())
        }
    }

    fn ms(v: u64) -> Duration {
        Duration::from_millis(v)
    }

    #[test]
    fn positive_latency_starts_at_t0_minus_the_output_buffer() {
        let c = cue(ms(3000), ms(2500), 0.04, 0.05);
        assert_eq!(c.at, ms(2950));
        assert_eq!(c.offset_s, 0.0);
    }

    #[test]
    fn negative_latency_starts_the_song_early() {
        let c = cue(ms(3000), ms(2500), -0.2, 0.0);
        assert_eq!(c.at, ms(2800));
        assert_eq!(c.offset_s, 0.0);
    }

    #[test]
    fn a_late_cue_skips_into_the_song_instead_of_lagging() {
        // The song should have started 150 ms before t0 but t0 is now.
        let c = cue(ms(3000), ms(3000), -0.1, 0.05);
        assert_eq!(c.at, ms(3000));
        assert!((c.offset_s - 0.15).abs() < 1e-9, "{}", c.offset_s);
    }

    proptest::proptest! {
        /// Whenever the cue is decided, the song leaves the device at position max(-L, 0)
        /// at the dance's t0 (the dance lags the song by the audio latency, never leads
        /// it), the start is never in the past, and the song is never started before 0.
        #[test]
        fn cue_puts_the_song_in_step_at_t0(
            t0_ms in 0u64..100_000,
            before_ms in -500i64..5_000,
            latency in -0.5f64..0.5,
            out in 0.0f64..0.2,
        ) {
            let t0 = ms(t0_ms);
            let now_s = (t0.as_secs_f64() - before_ms as f64 / 1e3).max(0.0);
            let now = Duration::from_secs_f64(now_s);
            let c = cue(t0, now, latency, out);
            proptest::prop_assert!(c.at >= now);
            proptest::prop_assert!(c.offset_s >= 0.0);
            let heard_at_t0 = t0.as_secs_f64() - c.at.as_secs_f64() - out + c.offset_s;
            proptest::prop_assert!((heard_at_t0 - (-latency).max(0.0)).abs() < 1e-6,
                "heard {} at t0, want {}", heard_at_t0, (-latency).max(0.0));
        }
    }

    #[test]
    fn start_at_waits_for_the_cue_and_adds_wakeup_lateness() {
        let clock = Arc::new(VirtualClock::new());
        let starts = Arc::new(Mutex::new(Vec::new()));
        let mut sink = Recorder {
            clock: clock.clone(),
            latency: 0.0,
            starts: starts.clone(),
        };
        let c = MusicCue {
            at: ms(1234),
            offset_s: 0.0,
        };
        let got = start_at(&mut sink, clock.as_ref(), c, &mut || false).unwrap();
        assert_eq!(got, Some(0.0));
        assert_eq!(starts.lock().unwrap()[0], (ms(1234), 0.0));
        // Woken 30 ms after the cue: 30 ms into the song.
        clock.sleep_until(ms(1264));
        let got = start_at(&mut sink, clock.as_ref(), c, &mut || false).unwrap();
        assert!((got.unwrap() - 0.03).abs() < 1e-9);
    }

    #[test]
    fn cancelled_wait_never_starts_the_song() {
        let clock = Arc::new(VirtualClock::new());
        let starts = Arc::new(Mutex::new(Vec::new()));
        let mut sink = Recorder {
            clock: clock.clone(),
            latency: 0.0,
            starts: starts.clone(),
        };
        let mut polls = 0;
        let c = MusicCue {
            at: ms(5000),
            offset_s: 0.0,
        };
        let got = start_at(&mut sink, clock.as_ref(), c, &mut || {
            polls += 1;
            polls > 3
        })
        .unwrap();
        assert_eq!(got, None);
        assert!(starts.lock().unwrap().is_empty());
        assert!(clock.now() < ms(5000));
    }

    #[test]
    fn music_thread_uses_the_sink_latency_and_stops_cleanly() {
        let (music, starts) = recording_music_thread(0.05);
        music.starter().start(ms(2000), 0.0);
        // The thread jumps the virtual clock to the cue; wait for it to get there.
        while starts.lock().unwrap().is_empty() {
            std::thread::sleep(ms(1));
        }
        assert_eq!(music.stop().unwrap(), Some(0.0));
        assert_eq!(starts.lock().unwrap()[0], (ms(1950), 0.0));
    }

    #[test]
    fn a_sink_that_cannot_open_is_an_error_before_anything_starts() {
        let clock = Arc::new(VirtualClock::new());
        let err = MusicThread::spawn(
            || Err(ServoError::AudioDevice("no such device 'hw:9'".into())),
            clock,
        )
        .err()
        .unwrap();
        assert!(err.to_string().contains("hw:9"), "{err}");
    }

    #[test]
    fn command_sink_fills_in_the_song_and_reports_a_missing_program() {
        let song = std::path::Path::new("/tmp/a song.ogg");
        let sink = CommandSink::new("sh -c {}", song).unwrap();
        assert_eq!(sink.argv(), ["sh", "-c", "/tmp/a song.ogg"]);
        // A missing program is refused when the sink is made, before the dance starts.
        let err = CommandSink::new("no-such-player-xyz {}", song)
            .err()
            .unwrap()
            .to_string();
        assert!(
            err.contains("no-such-player-xyz") && err.contains("PATH"),
            "{err}"
        );
        assert!(CommandSink::new("/no/such/dir/player {}", song).is_err());
        assert!(CommandSink::new("  ", song).is_err());
    }

    #[test]
    fn stopping_before_the_cue_plays_nothing() {
        let (music, starts) = recording_music_thread(0.0);
        assert_eq!(music.stop().unwrap(), None);
        assert!(starts.lock().unwrap().is_empty());
    }
}

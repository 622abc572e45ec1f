//! Running the player for real: the serial loop on its own named thread, tokio watching
//! for Ctrl-C beside it (rust-stack §9: a dedicated thread sleeping to absolute deadlines
//! beats `tokio::time::interval` on jitter).

use crate::clock::RealClock;
use crate::player::{PlayOptions, PlayReport, Player};
use crate::ServoBus;
use crate::ServoError;
use dancebot_retarget::{Robot, Trajectory};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Play `traj` on `bus` in real time until it ends, a fault stops it, or Ctrl-C.
/// `on_music_start` gets the wall-clock delay from now until the music's t = 0.
pub fn play_realtime(
    bus: &mut dyn ServoBus,
    robot: &Robot,
    traj: &Trajectory,
    opts: PlayOptions,
    on_music_start: &mut (dyn FnMut(Duration) + Send),
) -> Result<PlayReport, ServoError> {
    let clock = RealClock::new();
    let stop = AtomicBool::new(false);
    let player = Player::new(bus, robot, traj, opts, &clock)?;
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| ServoError::Options(format!("starting the signal runtime: {e}")))?;
    std::thread::scope(|s| {
        let (done_tx, done_rx) = tokio::sync::oneshot::channel::<()>();
        let stop = &stop;
        let clock = &clock;
        let worker = std::thread::Builder::new()
            .name("servo-loop".into())
            .spawn_scoped(s, move || {
                let r = player.run(traj, stop, &mut |t0| {
                    on_music_start(t0.saturating_sub(crate::Clock::now(clock)))
                });
                let _ = done_tx.send(());
                r
            })
            .map_err(|e| ServoError::Options(format!("starting the servo thread: {e}")))?;
        rt.block_on(async {
            tokio::select! {
                _ = tokio::signal::ctrl_c() => stop.store(true, Ordering::SeqCst),
                _ = done_rx => {}
            }
        });
        worker
            .join()
            .unwrap_or_else(|_| Err(ServoError::Options("servo thread panicked".into())))
    })
}

//! The sound card sink (feature `audio`): decoded samples into rodio's mixer.

use super::MusicSink;
use crate::ServoError;
use rodio::cpal::traits::HostTrait;
use rodio::cpal::BufferSize;
use rodio::{cpal, DeviceSinkBuilder, MixerDeviceSink, Source};
use std::num::NonZero;
use std::time::Duration;

/// Names of the output devices the default audio host lists.
pub fn output_devices() -> Result<Vec<String>, ServoError> {
    let devices = cpal::default_host()
        .output_devices()
        .map_err(|e| ServoError::AudioDevice(format!("cannot list output devices: {e}")))?;
    Ok(devices.map(|d| d.to_string()).collect())
}

/// A song held in memory, played on an output device.
pub struct DeviceSink {
    out: MixerDeviceSink,
    song: rodio::buffer::SamplesBuffer,
}

impl DeviceSink {
    /// Open `device` (by the name [`output_devices`] lists; `None`: the default output) for
    /// interleaved `samples` with `channels` channels at `sample_rate` Hz.
    pub fn open(
        device: Option<&str>,
        samples: Vec<f32>,
        channels: u16,
        sample_rate: u32,
    ) -> Result<Self, ServoError> {
        let (Some(ch), Some(rate)) = (NonZero::new(channels), NonZero::new(sample_rate)) else {
            return Err(ServoError::AudioSong(format!(
                "{channels} channels at {sample_rate} Hz cannot be played"
            )));
        };
        if samples.is_empty() {
            return Err(ServoError::AudioSong("the song has no samples".into()));
        }
        let mut out = match device {
            None => DeviceSinkBuilder::open_default_sink().map_err(|e| {
                ServoError::AudioDevice(format!(
                    "cannot open the default output device: {}",
                    chain(&e)
                ))
            })?,
            Some(name) => {
                let host = cpal::default_host();
                let devices = host.output_devices().map_err(|e| {
                    ServoError::AudioDevice(format!("cannot list output devices: {e}"))
                })?;
                let mut names = Vec::new();
                let mut found = None;
                for d in devices {
                    let n = d.to_string();
                    if n == name && found.is_none() {
                        found = Some(d);
                    }
                    names.push(n);
                }
                let Some(d) = found else {
                    return Err(ServoError::AudioDevice(format!(
                        "no output device named {name:?} (available: {})",
                        if names.is_empty() {
                            "none".to_string()
                        } else {
                            names.join(", ")
                        }
                    )));
                };
                DeviceSinkBuilder::from_device(d)
                    .and_then(|b| b.open_stream())
                    .map_err(|e| {
                        ServoError::AudioDevice(format!("cannot open {name:?}: {}", chain(&e)))
                    })?
            }
        };
        out.log_on_drop(false);
        Ok(Self {
            out,
            song: rodio::buffer::SamplesBuffer::new(ch, rate, samples),
        })
    }
}

/// An error with its sources, so "Could not find any output device" keeps cpal's reason.
fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut src = e.source();
    while let Some(c) = src {
        s.push_str(&format!(": {c}"));
        src = c.source();
    }
    s
}

impl MusicSink for DeviceSink {
    fn output_latency_s(&self) -> f64 {
        let c = self.out.config();
        match c.buffer_size() {
            BufferSize::Fixed(frames) => f64::from(*frames) / f64::from(c.sample_rate().get()),
            _ => 0.0,
        }
    }

    fn play_from(&mut self, offset_s: f64) -> Result<(), ServoError> {
        let skip = Duration::from_secs_f64(offset_s.max(0.0));
        self.out.mixer().add(self.song.clone().skip_duration(skip));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// No machine here has a device by this name; CI without the feature skips this.
    #[test]
    fn a_device_that_does_not_exist_is_a_clear_error() {
        let err = DeviceSink::open(Some("no-such-card-42"), vec![0.0; 100], 1, 44_100)
            .err()
            .expect("opened a device that does not exist");
        let msg = err.to_string();
        assert!(msg.contains("no-such-card-42"), "{msg}");
        assert!(msg.starts_with("audio output:"), "{msg}");
    }

    /// Whatever this machine has (no sound card here): opening the default output either
    /// works or says why, never panics.
    #[test]
    fn the_default_device_opens_or_says_why() {
        if let Err(e) = DeviceSink::open(None, vec![0.0; 100], 1, 44_100) {
            assert!(
                e.to_string()
                    .starts_with("audio output: cannot open the default"),
                "{e}"
            );
        }
    }

    #[test]
    fn an_empty_song_is_refused() {
        let err = DeviceSink::open(None, vec![], 1, 44_100).err().unwrap();
        assert!(err.to_string().contains("no samples"), "{err}");
        let err = DeviceSink::open(None, vec![0.0], 0, 44_100).err().unwrap();
        assert!(err.to_string().contains("0 channels"), "{err}");
    }
}

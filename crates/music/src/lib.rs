//! dancebot-music: everything the pipeline needs from a song.
//!
//! Owns decoding (symphonia), resampling to the model rate 15 360 Hz, GCDance's STFT
//! feature, onset strength, tempo, the beat tracker, downbeats and 8-count phrases, beat
//! metrics (F-measure, BAS), and the [`Song`] value the generators consume.

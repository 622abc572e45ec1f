//! The user's beats: beat files as the common tools write them.
//!
//! One beat per line, the time in seconds first, then optionally its number in the bar:
//! - madmom / mir_eval `.beats` (`0.0913\t1`, or the time alone), `#` comments;
//! - Sonic Visualiser CSV exports of a time-instants layer (`0.464399092,1` or
//!   `0.464399092,"1.2"`: bar.beat labels give the beat number after the dot);
//! - Audacity label tracks (`start\tend\tlabel`, point labels have start = end; the label is
//!   the beat number when it is one, and ignored otherwise; `\`-lines of spectral
//!   selections are skipped).
//!
//! A line that is none of these is an error naming the file, the line and the problem;
//! times must increase.

use crate::MusicError;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Beats read from a file (or given in code).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UserBeats {
    /// Where they came from.
    pub path: PathBuf,
    /// Beat times, seconds, increasing.
    pub times_s: Vec<f64>,
    /// Number of each beat in its bar (1 = downbeat), when the file gives one for every beat.
    pub beat_numbers: Option<Vec<u32>>,
}

impl UserBeats {
    /// Times of the beats numbered 1, when the file numbers its beats.
    pub fn downbeat_times_s(&self) -> Option<Vec<f64>> {
        let n = self.beat_numbers.as_ref()?;
        Some(
            self.times_s
                .iter()
                .zip(n)
                .filter_map(|(&t, &k)| (k == 1).then_some(t))
                .collect(),
        )
    }
}

/// Reads a beat file (see the module doc for the formats).
pub fn read_beats_file(path: impl AsRef<Path>) -> Result<UserBeats, MusicError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|source| MusicError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_beats(&text, path)
}

/// A beat number from a label: `3`, `"3"`, or Sonic Visualiser's `2.3` (bar 2, beat 3).
fn beat_number(label: &str) -> Option<u32> {
    let l = label.trim().trim_matches('"').trim();
    if let Ok(n) = l.parse::<u32>() {
        return Some(n);
    }
    let (bar, beat) = l.split_once('.')?;
    bar.parse::<u32>().ok()?;
    beat.parse::<u32>().ok()
}

/// Parses beat-file text; `path` names errors.
pub fn parse_beats(text: &str, path: &Path) -> Result<UserBeats, MusicError> {
    let err = |line: usize, problem: String| MusicError::BeatFile {
        path: path.to_path_buf(),
        line,
        problem,
    };
    let mut times = Vec::new();
    let mut numbers: Vec<Option<u32>> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') || line.starts_with('\\') {
            continue;
        }
        let fields: Vec<&str> = if line.contains(',') {
            line.split(',').map(str::trim).collect()
        } else {
            line.split_whitespace().collect()
        };
        let t: f64 = fields[0].trim_matches('"').parse().map_err(|_| {
            err(
                line_no,
                format!(
                    "{:?} is not a time in seconds (expected `time [beat-number]` per line)",
                    fields[0]
                ),
            )
        })?;
        if !t.is_finite() || t < 0.0 {
            return Err(err(line_no, format!("beat time {t} is not a time ≥ 0")));
        }
        // Audacity: start, end, label (tab-separated, end a time ≥ start).
        let label = if !line.contains(',') && fields.len() >= 3 {
            match fields[1].parse::<f64>() {
                Ok(end) if end >= t => Some(fields[2..].join(" ")),
                _ => Some(fields[1..].join(" ")),
            }
        } else {
            fields.get(1).map(|s| s.to_string())
        };
        let number = match &label {
            None => None,
            Some(l) => {
                let n = beat_number(l);
                // Only madmom's two-column form promises a number; a non-numeric label in an
                // Audacity or Sonic Visualiser export is a name, not an error.
                if n.is_none() && !line.contains(',') && fields.len() == 2 {
                    return Err(err(
                        line_no,
                        format!("{:?} is not a beat number (1 = downbeat)", fields[1]),
                    ));
                }
                if n == Some(0) {
                    return Err(err(line_no, "beat number 0: beats count from 1".into()));
                }
                n
            }
        };
        if let Some(&prev) = times.last() {
            if t <= prev {
                return Err(err(
                    line_no,
                    format!("beat at {t} s does not come after the previous one at {prev} s"),
                ));
            }
        }
        times.push(t);
        numbers.push(number);
    }
    if times.is_empty() {
        return Err(MusicError::NoBeats {
            path: path.to_path_buf(),
        });
    }
    let beat_numbers = numbers.iter().copied().collect::<Option<Vec<u32>>>();
    Ok(UserBeats {
        path: path.to_path_buf(),
        times_s: times,
        beat_numbers,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<UserBeats, MusicError> {
        parse_beats(s, Path::new("song.beats"))
    }

    #[test]
    fn reads_madmom_beats_with_numbers() {
        let b = parse("# comment\n0.0913\t1\n0.7997\t2\n1.4806\t3\n2.1478\t4\n").unwrap();
        assert_eq!(b.times_s, vec![0.0913, 0.7997, 1.4806, 2.1478]);
        assert_eq!(b.beat_numbers, Some(vec![1, 2, 3, 4]));
        assert_eq!(b.downbeat_times_s(), Some(vec![0.0913]));
    }

    #[test]
    fn reads_times_alone() {
        let b = parse("0.5\n1.0\n\n1.5\n").unwrap();
        assert_eq!(b.times_s, vec![0.5, 1.0, 1.5]);
        assert_eq!(b.beat_numbers, None);
        assert_eq!(b.downbeat_times_s(), None);
    }

    #[test]
    fn reads_sonic_visualiser_csv() {
        let b = parse("0.464399092,\"1.1\"\n0.928798185,\"1.2\"\n1.393197278,\"1.3\"\n").unwrap();
        assert_eq!(b.times_s.len(), 3);
        assert_eq!(b.beat_numbers, Some(vec![1, 2, 3]));
        let b = parse("0.5,1\n1.0,2\n").unwrap();
        assert_eq!(b.beat_numbers, Some(vec![1, 2]));
        // Plain names are labels, not beat numbers.
        let b = parse("0.5,kick\n1.0,snare\n").unwrap();
        assert_eq!(b.beat_numbers, None);
    }

    #[test]
    fn reads_audacity_labels() {
        let b = parse("0.500000\t0.500000\t1\n\\\t100.0\t2000.0\n1.000000\t1.000000\t2\n").unwrap();
        assert_eq!(b.times_s, vec![0.5, 1.0]);
        assert_eq!(b.beat_numbers, Some(vec![1, 2]));
        let b = parse("0.5\t0.5\tbeat one\n1.0\t1.0\tbeat two\n").unwrap();
        assert_eq!(b.beat_numbers, None);
    }

    #[test]
    fn errors_name_the_file_and_line() {
        let e = parse("0.5\n1.0\nabc\n").unwrap_err().to_string();
        assert!(e.starts_with("song.beats:3: \"abc\" is not a time"), "{e}");
        let e = parse("0.5\n0.4\n").unwrap_err().to_string();
        assert!(
            e.starts_with("song.beats:2: beat at 0.4 s does not come after"),
            "{e}"
        );
        let e = parse("0.5 x\n").unwrap_err().to_string();
        assert!(
            e.starts_with("song.beats:1: \"x\" is not a beat number"),
            "{e}"
        );
        let e = parse("# nothing\n\n").unwrap_err().to_string();
        assert_eq!(
            e,
            "song.beats: no beats in the file (expected one time in seconds per line)"
        );
        let e = parse("-1\n").unwrap_err().to_string();
        assert!(e.starts_with("song.beats:1: beat time -1"), "{e}");
    }
}

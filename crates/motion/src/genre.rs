//! The 16 FineDance dance genres (`style2` of FineDance `dance_lable_data.json`, the
//! labels GCDance puts in its text prompt) and their three families.
//!
//! It lives here, at the bottom of the crate graph, because both generators need it:
//! `gcdance` (prompt text) and `choreo` (move vocabulary), and neither may depend on
//! the other.

use std::fmt;
use std::str::FromStr;

/// A FineDance `style2` genre. Names are spelled exactly as in the dataset.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub enum Genre {
    Breaking,
    Chinese,
    Choreography,
    Dai,
    DunHuang,
    HanTang,
    Hiphop,
    Jazz,
    Korean,
    Kun,
    Locking,
    Miao,
    Popping,
    ShenYun,
    Urban,
    Wei,
}

/// The coarse grouping of the genres used by the choreographer's move vocabulary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum GenreFamily {
    /// Popping, Locking, Breaking, Hiphop, Urban, Korean, Choreography, Jazz.
    Street,
    /// ShenYun, HanTang, Kun, Chinese, DunHuang.
    ChineseClassical,
    /// Dai, Miao, Wei.
    Folk,
}

/// A genre name that is not one of the 16.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown genre {0:?}; expected one of {names}", names = Genre::names())]
pub struct UnknownGenreError(pub String);

impl Genre {
    /// All 16 genres, alphabetical (the order of the GCDance spec table). The code has no
    /// integer label mapping, so this order is ours, not upstream's.
    pub const ALL: [Genre; 16] = [
        Genre::Breaking,
        Genre::Chinese,
        Genre::Choreography,
        Genre::Dai,
        Genre::DunHuang,
        Genre::HanTang,
        Genre::Hiphop,
        Genre::Jazz,
        Genre::Korean,
        Genre::Kun,
        Genre::Locking,
        Genre::Miao,
        Genre::Popping,
        Genre::ShenYun,
        Genre::Urban,
        Genre::Wei,
    ];

    /// The dataset spelling ("HanTang", "DunHuang", ...).
    pub fn name(self) -> &'static str {
        match self {
            Genre::Breaking => "Breaking",
            Genre::Chinese => "Chinese",
            Genre::Choreography => "Choreography",
            Genre::Dai => "Dai",
            Genre::DunHuang => "DunHuang",
            Genre::HanTang => "HanTang",
            Genre::Hiphop => "Hiphop",
            Genre::Jazz => "Jazz",
            Genre::Korean => "Korean",
            Genre::Kun => "Kun",
            Genre::Locking => "Locking",
            Genre::Miao => "Miao",
            Genre::Popping => "Popping",
            Genre::ShenYun => "ShenYun",
            Genre::Urban => "Urban",
            Genre::Wei => "Wei",
        }
    }

    /// The family the genre belongs to.
    pub fn family(self) -> GenreFamily {
        match self {
            Genre::Popping
            | Genre::Locking
            | Genre::Breaking
            | Genre::Hiphop
            | Genre::Urban
            | Genre::Korean
            | Genre::Choreography
            | Genre::Jazz => GenreFamily::Street,
            Genre::ShenYun | Genre::HanTang | Genre::Kun | Genre::Chinese | Genre::DunHuang => {
                GenreFamily::ChineseClassical
            }
            Genre::Dai | Genre::Miao | Genre::Wei => GenreFamily::Folk,
        }
    }

    /// GCDance's text prompt for this genre (spec §3): "This is a Popping type of music."
    pub fn prompt(self) -> String {
        format!("This is a {} type of music.", self.name())
    }

    /// All names, comma separated, for error messages and `--help`.
    pub fn names() -> String {
        Genre::ALL.map(Genre::name).join(", ")
    }
}

impl fmt::Display for Genre {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Genre {
    type Err = UnknownGenreError;

    /// Case-insensitive; also accepts "hip-hop", "hip hop", "dun_huang" and the like
    /// (separators are ignored).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let key: String = s
            .chars()
            .filter(|c| !matches!(c, '-' | '_' | ' '))
            .flat_map(char::to_lowercase)
            .collect();
        Genre::ALL
            .into_iter()
            .find(|g| g.name().to_lowercase() == key)
            .ok_or_else(|| UnknownGenreError(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_case_insensitively() {
        for g in Genre::ALL {
            assert_eq!(g.name().parse::<Genre>().unwrap(), g);
            assert_eq!(g.name().to_uppercase().parse::<Genre>().unwrap(), g);
            assert_eq!(g.to_string(), g.name());
        }
        assert_eq!("hip-hop".parse::<Genre>().unwrap(), Genre::Hiphop);
        assert_eq!("dun_huang".parse::<Genre>().unwrap(), Genre::DunHuang);
    }

    #[test]
    fn unknown_name_is_an_error_listing_the_choices() {
        let err = "salsa".parse::<Genre>().unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("\"salsa\""), "{msg}");
        assert!(msg.contains("ShenYun"), "{msg}");
    }

    #[test]
    fn families_match_the_dataset_grouping() {
        let count = |f| Genre::ALL.iter().filter(|g| g.family() == f).count();
        assert_eq!(count(GenreFamily::Street), 8);
        assert_eq!(count(GenreFamily::ChineseClassical), 5);
        assert_eq!(count(GenreFamily::Folk), 3);
        assert_eq!(Genre::Miao.family(), GenreFamily::Folk);
        assert_eq!(Genre::Kun.family(), GenreFamily::ChineseClassical);
    }

    #[test]
    fn prompt_uses_the_gcdance_template() {
        assert_eq!(Genre::Popping.prompt(), "This is a Popping type of music.");
    }
}

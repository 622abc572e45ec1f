//! The 16 FineDance dance genres (`style2` of FineDance `dance_lable_data.json`, the
//! labels GCDance puts in its text prompt) and their three families.
//!
//! It lives here, at the bottom of the crate graph, because both generators need it:
//! `gcdance` (prompt text) and `choreo` (move vocabulary), and neither may depend on
//! the other.

use std::fmt;
use std::str::FromStr;

/// A FineDance `style2` genre. Names are spelled exactly as in the dataset. The
/// discriminant is the row of a genre-embedding table: alphabetical, as in the spec's §3
/// table (the official code has no integer labels, so this order is ours).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub enum Genre {
    Breaking = 0,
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

/// Number of genres.
pub const N_GENRES: usize = 16;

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

/// A genre name that is not one of the 16 labels or their common spellings.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown genre {given:?}; expected one of: {names}", names = Genre::names())]
pub struct UnknownGenre {
    pub given: String,
}

impl Genre {
    /// All 16 genres, alphabetical (the order of the GCDance spec table). The code has no
    /// integer label mapping, so this order is ours, not upstream's.
    pub const ALL: [Genre; N_GENRES] = [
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

    /// Row in a genre table (`Genre::ALL[g.index()] == g`).
    pub fn index(self) -> usize {
        self as usize
    }

    /// Inverse of [`Genre::index`].
    pub fn from_index(i: usize) -> Option<Genre> {
        Genre::ALL.get(i).copied()
    }

    /// The dataset spelling ("HanTang", "DunHuang", ...), as it appears in the prompt.
    pub fn label(self) -> &'static str {
        self.name()
    }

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

    /// A one-line human description (what the label means in FineDance).
    pub fn summary(self) -> &'static str {
        match self {
            Genre::Breaking => "b-boying: toprock, footwork, power moves and freezes",
            Genre::Chinese => "Chinese folk-style stage dance (fans, ribbons, umbrellas)",
            Genre::Choreography => "contemporary / lyrical choreography",
            Genre::Dai => "Dai ethnic dance from Yunnan (peacock dance)",
            Genre::DunHuang => "Dunhuang mural dance (flying apsaras)",
            Genre::HanTang => "Han-Tang classical court dance with long sleeves",
            Genre::Hiphop => "hip-hop grooves, bounce and rock",
            Genre::Jazz => "jazz / jazz-funk: kicks, turns, isolations",
            Genre::Korean => "K-pop idol choreography",
            Genre::Kun => "Kunqu opera movement",
            Genre::Locking => "funk locking: locks, points, wrist rolls",
            Genre::Miao => "Miao ethnic dance from Guizhou (silver, lusheng)",
            Genre::Popping => "popping, boogaloo and robot: hits and isolations",
            Genre::ShenYun => "Shenyun: Chinese classical dance body rhyme",
            Genre::Urban => "urban dance choreography",
            Genre::Wei => "Uyghur (Weizu) dance from Xinjiang",
        }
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
    type Err = UnknownGenre;

    /// Case-insensitive, ignoring spaces and punctuation; accepts the label and common
    /// spellings ("hip-hop", "k-pop", "b-boy", "Shen Yun", "Uyghur", "kunqu", ...).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let key: String = s
            .chars()
            .filter(|c| c.is_alphanumeric())
            .flat_map(char::to_lowercase)
            .collect();
        let g = match key.as_str() {
            "breaking" | "breakdance" | "breakdancing" | "bboy" | "bgirl" | "bboying" => {
                Genre::Breaking
            }
            "chinese" => Genre::Chinese,
            "choreography" | "contemporary" => Genre::Choreography,
            "dai" => Genre::Dai,
            "dunhuang" => Genre::DunHuang,
            "hantang" => Genre::HanTang,
            "hiphop" => Genre::Hiphop,
            "jazz" => Genre::Jazz,
            "korean" | "kpop" => Genre::Korean,
            "kun" | "kunqu" => Genre::Kun,
            "locking" => Genre::Locking,
            "miao" | "hmong" => Genre::Miao,
            "popping" => Genre::Popping,
            "shenyun" => Genre::ShenYun,
            "urban" => Genre::Urban,
            "wei" | "weizu" | "uyghur" | "uighur" => Genre::Wei,
            _ => {
                return Err(UnknownGenre {
                    given: s.to_string(),
                })
            }
        };
        Ok(g)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_case_insensitively() {
        for (i, g) in Genre::ALL.into_iter().enumerate() {
            assert_eq!(g.index(), i);
            assert_eq!(Genre::from_index(i), Some(g));
            assert_eq!(g.name().parse::<Genre>().unwrap(), g);
            assert_eq!(g.name().to_uppercase().parse::<Genre>().unwrap(), g);
            assert_eq!(g.to_string(), g.name());
        }
        assert_eq!("hip-hop".parse::<Genre>().unwrap(), Genre::Hiphop);
        assert_eq!("dun_huang".parse::<Genre>().unwrap(), Genre::DunHuang);
        assert_eq!("K-pop".parse::<Genre>().unwrap(), Genre::Korean);
        assert_eq!(Genre::from_index(N_GENRES), None);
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

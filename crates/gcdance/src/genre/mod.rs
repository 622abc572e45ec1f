//! The 16 FineDance genres (`style2` labels of `dance_lable_data.json`, spec §3), the
//! official text prompt, and a free-text → genre classifier that needs no downloaded model.
//!
//! The [`Genre`] enum itself lives in `dancebot-motion` (both generators need it); it is
//! re-exported here. Nothing in this module loads a model: the choreographer parses genres
//! and classifies descriptions without a checkpoint.

mod classifier;
mod table;

pub use classifier::{classify, Classification, GenreClassifier, LabelledText};
pub use table::GenreTable;

pub use dancebot_motion::genre::{Genre, GenreFamily, UnknownGenre, N_GENRES};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_round_trip_and_order_is_alphabetical() {
        for (i, g) in Genre::ALL.iter().enumerate() {
            assert_eq!(g.index(), i);
            assert_eq!(Genre::from_index(i), Some(*g));
            assert_eq!(g.label().parse::<Genre>().unwrap(), *g);
            assert_eq!(g.label().to_uppercase().parse::<Genre>().unwrap(), *g);
        }
        let mut labels: Vec<_> = Genre::ALL
            .iter()
            .map(|g| g.label().to_lowercase())
            .collect();
        let sorted = {
            let mut s = labels.clone();
            s.sort();
            s
        };
        assert_eq!(labels, sorted);
        labels.dedup();
        assert_eq!(labels.len(), N_GENRES);
        assert_eq!(Genre::from_index(16), None);
    }

    #[test]
    fn prompt_is_the_official_template() {
        assert_eq!(Genre::Popping.prompt(), "This is a Popping type of music.");
        assert_eq!(Genre::HanTang.prompt(), "This is a HanTang type of music.");
    }

    #[test]
    fn aliases_and_errors() {
        assert_eq!("K-Pop".parse::<Genre>().unwrap(), Genre::Korean);
        assert_eq!("hip hop".parse::<Genre>().unwrap(), Genre::Hiphop);
        assert_eq!("Shen Yun".parse::<Genre>().unwrap(), Genre::ShenYun);
        let e = "salsa".parse::<Genre>().unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("salsa") && msg.contains("DunHuang"), "{msg}");
    }
}

//! Free-text → genre: a small linear model over word and character n-grams, trained at
//! first use on the hand-written descriptions in `data/genre_descriptions.txt` (the paper's
//! classifier is not in the official code, spec §9.2, so this is our own).
//!
//! Why this design: no model download is allowed, the texts are short, and character
//! n-grams make spelling variants ("hip-hop", "hiphop", "boogaloo") land on shared features.
//! A softmax regression gives calibrated-enough probabilities; an extra "evidence" score
//! (best cosine similarity to any training description) catches text that matches nothing,
//! which a softmax alone would still spread over the genres and silently guess.

use super::{Genre, N_GENRES};
use serde::Serialize;
use std::collections::HashMap;
use std::sync::OnceLock;

/// A description with its genre (training or test data).
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledText {
    pub genre: Genre,
    pub text: String,
}

/// The outcome of [`classify`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Classification {
    /// The chosen genre, or `None` when the text matches no genre well enough
    /// (see [`Classification::closest`] for the candidates then).
    pub genre: Option<Genre>,
    /// Probability of the top-ranked genre (0..1).
    pub confidence: f64,
    /// All 16 genres with their probabilities, best first.
    pub ranked: Vec<(Genre, f64)>,
    /// Best cosine similarity between the text and any training description (0..1); low
    /// means the words are unlike anything the classifier knows.
    pub evidence: f64,
}

impl Classification {
    /// The `n` most likely genres, best first.
    pub fn closest(&self, n: usize) -> &[(Genre, f64)] {
        &self.ranked[..n.min(self.ranked.len())]
    }
}

/// Below this evidence the text shares (almost) nothing with any description.
const MIN_EVIDENCE: f64 = 0.12;
/// Below this top probability the model is torn between several genres.
const MIN_CONFIDENCE: f64 = 0.30;

/// The hand-written descriptions, split deterministically: within each genre every 5th
/// line is held out. Returns (train, test).
pub fn descriptions() -> (Vec<LabelledText>, Vec<LabelledText>) {
    let raw = include_str!("../../data/genre_descriptions.txt");
    let mut counts = [0usize; N_GENRES];
    let (mut train, mut test) = (Vec::new(), Vec::new());
    for line in raw.lines() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let (label, text) = line
            .split_once('|')
            .expect("genre_descriptions.txt: every line is <Genre>|<text>");
        let genre: Genre = label
            .parse()
            .expect("genre_descriptions.txt: known genre label");
        counts[genre.index()] += 1;
        let item = LabelledText {
            genre,
            text: text.to_string(),
        };
        if counts[genre.index()] % 5 == 0 {
            test.push(item);
        } else {
            train.push(item);
        }
    }
    (train, test)
}

/// Classify free text with the built-in model (trained once on all descriptions).
pub fn classify(text: &str) -> Classification {
    static MODEL: OnceLock<GenreClassifier> = OnceLock::new();
    MODEL
        .get_or_init(|| {
            let (mut all, test) = descriptions();
            all.extend(test);
            GenreClassifier::train(&all)
        })
        .classify(text)
}

/// Words that carry no genre information; dropping them sharpens the evidence score.
const STOP_WORDS: &[&str] = &[
    "a", "an", "the", "and", "or", "with", "to", "of", "in", "on", "like", "its", "his", "her",
    "their", "by", "for", "from", "at", "into", "is", "this", "that", "some", "then", "every",
    "dance", "dancing", "dancer", "dancers", "style", "music", "song", "type", "move", "moves",
];

/// Multi-word spellings folded into one token before featurising.
const PHRASES: &[(&str, &str)] = &[
    ("k pop", "kpop"),
    ("hip hop", "hiphop"),
    ("b boy", "bboy"),
    ("b girl", "bgirl"),
    ("break dance", "breakdance"),
    ("shen yun", "shenyun"),
    ("han tang", "hantang"),
    ("dun huang", "dunhuang"),
    ("r n b", "rnb"),
    ("r b", "rnb"),
];

fn tokens(text: &str) -> Vec<String> {
    let cleaned: String = text
        .chars()
        .map(|c| {
            if c.is_alphanumeric() {
                c.to_lowercase().next().unwrap_or(c)
            } else {
                ' '
            }
        })
        .collect();
    let mut joined = format!(
        " {} ",
        cleaned.split_whitespace().collect::<Vec<_>>().join(" ")
    );
    for (from, to) in PHRASES {
        joined = joined.replace(&format!(" {from} "), &format!(" {to} "));
    }
    joined
        .split_whitespace()
        .filter(|w| !STOP_WORDS.contains(w))
        .map(str::to_string)
        .collect()
}

/// Sparse feature counts: words, word bigrams, and character 3..5-grams of each word.
fn raw_features(text: &str) -> HashMap<String, f64> {
    let toks = tokens(text);
    let mut f = HashMap::new();
    for (i, w) in toks.iter().enumerate() {
        *f.entry(format!("w:{w}")).or_insert(0.0) += 1.0;
        if let Some(next) = toks.get(i + 1) {
            *f.entry(format!("b:{w}_{next}")).or_insert(0.0) += 1.0;
        }
        let chars: Vec<char> = format!("<{w}>").chars().collect();
        for n in 3..=5 {
            for win in chars.windows(n) {
                let g: String = win.iter().collect();
                // Character grams count less than whole words: they are many per word.
                *f.entry(format!("c:{g}")).or_insert(0.0) += 0.3;
            }
        }
    }
    f
}

/// Trained classifier: vocabulary with idf weights and a 16-way linear softmax.
#[derive(Debug, Clone)]
pub struct GenreClassifier {
    vocab: HashMap<String, usize>,
    idf: Vec<f64>,
    /// weights[genre][feature]
    weights: Vec<Vec<f64>>,
    bias: Vec<f64>,
    /// Training vectors, kept for the evidence (nearest-description) score.
    train_vecs: Vec<Vec<(usize, f64)>>,
}

impl GenreClassifier {
    /// Fit on labelled descriptions. Deterministic (fixed epoch order, no randomness).
    pub fn train(data: &[LabelledText]) -> Self {
        let raws: Vec<_> = data.iter().map(|d| raw_features(&d.text)).collect();
        let mut vocab: HashMap<String, usize> = HashMap::new();
        let mut df: Vec<f64> = Vec::new();
        for r in &raws {
            let mut keys: Vec<&String> = r.keys().collect();
            keys.sort();
            for k in keys {
                let next = vocab.len();
                let id = *vocab.entry(k.clone()).or_insert(next);
                if id == df.len() {
                    df.push(0.0);
                }
                df[id] += 1.0;
            }
        }
        let n = data.len() as f64;
        let idf: Vec<f64> = df
            .iter()
            .map(|d| ((1.0 + n) / (1.0 + d)).ln() + 1.0)
            .collect();
        let mut me = GenreClassifier {
            vocab,
            idf,
            weights: vec![Vec::new(); N_GENRES],
            bias: vec![0.0; N_GENRES],
            train_vecs: Vec::new(),
        };
        me.train_vecs = raws.iter().map(|r| me.vectorise(r)).collect();
        let dim = me.idf.len();
        me.weights = vec![vec![0.0; dim]; N_GENRES];
        // Plain SGD on the softmax cross-entropy with a small L2 penalty (applied lazily
        // per touched feature, enough for a few hundred short texts).
        let (lr, l2, epochs) = (0.8, 1e-4, 60);
        for epoch in 0..epochs {
            let step = lr / (1.0 + epoch as f64 * 0.05);
            let vecs = std::mem::take(&mut me.train_vecs);
            for (x, item) in vecs.iter().zip(data) {
                let p = me.probabilities(x);
                for (g, pg) in p.iter().enumerate() {
                    let target = if g == item.genre.index() { 1.0 } else { 0.0 };
                    let grad = pg - target;
                    for &(j, v) in x {
                        let w = &mut me.weights[g][j];
                        *w -= step * (grad * v + l2 * *w);
                    }
                    me.bias[g] -= step * grad * 0.1;
                }
            }
            me.train_vecs = vecs;
        }
        me
    }

    /// tf-idf vector with sublinear tf, L2-normalised; unknown features dropped.
    fn vectorise(&self, raw: &HashMap<String, f64>) -> Vec<(usize, f64)> {
        let mut v: Vec<(usize, f64)> = raw
            .iter()
            .filter_map(|(k, c)| {
                self.vocab
                    .get(k)
                    .map(|&id| (id, (1.0 + c.ln().max(-1.0)) * self.idf[id]))
            })
            .collect();
        v.sort_by_key(|&(id, _)| id);
        let norm = v.iter().map(|(_, x)| x * x).sum::<f64>().sqrt();
        if norm > 0.0 {
            v.iter_mut().for_each(|(_, x)| *x /= norm);
        }
        v
    }

    fn probabilities(&self, x: &[(usize, f64)]) -> [f64; N_GENRES] {
        let mut z = [0.0; N_GENRES];
        for (g, zg) in z.iter_mut().enumerate() {
            *zg = self.bias[g] + x.iter().map(|&(j, v)| self.weights[g][j] * v).sum::<f64>();
        }
        let m = z.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let mut s = 0.0;
        for zg in z.iter_mut() {
            *zg = (*zg - m).exp();
            s += *zg;
        }
        z.map(|e| e / s)
    }

    /// Classify one text. The "evidence" uses the un-normalised overlap: the share of the
    /// text's own features the vocabulary knows, times the best cosine to a description.
    pub fn classify(&self, text: &str) -> Classification {
        let raw = raw_features(text);
        let x = self.vectorise(&raw);
        let known = if raw.is_empty() {
            0.0
        } else {
            raw.keys().filter(|k| self.vocab.contains_key(*k)).count() as f64 / raw.len() as f64
        };
        let best_cos = self
            .train_vecs
            .iter()
            .map(|t| sparse_dot(&x, t))
            .fold(0.0, f64::max);
        let evidence = best_cos * known.sqrt();
        let p = self.probabilities(&x);
        let mut ranked: Vec<(Genre, f64)> = Genre::ALL.iter().map(|&g| (g, p[g.index()])).collect();
        ranked.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        let confidence = ranked[0].1;
        // A short text that simply names a genre ("k-pop", "jazz") is unambiguous.
        let named = if tokens(text).len() <= 3 {
            tokens(text).iter().find_map(|t| t.parse::<Genre>().ok())
        } else {
            None
        };
        let genre = match named {
            Some(g) => Some(g),
            None if x.is_empty() || evidence < MIN_EVIDENCE || confidence < MIN_CONFIDENCE => None,
            None => Some(ranked[0].0),
        };
        Classification {
            genre,
            confidence,
            ranked,
            evidence,
        }
    }

    /// Fraction of `data` classified as its own genre (a `None` answer counts as wrong).
    pub fn accuracy(&self, data: &[LabelledText]) -> f64 {
        let ok = data
            .iter()
            .filter(|d| self.classify(&d.text).genre == Some(d.genre))
            .count();
        ok as f64 / data.len().max(1) as f64
    }
}

fn sparse_dot(a: &[(usize, f64)], b: &[(usize, f64)]) -> f64 {
    let (mut i, mut j, mut s) = (0, 0, 0.0);
    while i < a.len() && j < b.len() {
        match a[i].0.cmp(&b[j].0) {
            std::cmp::Ordering::Less => i += 1,
            std::cmp::Ordering::Greater => j += 1,
            std::cmp::Ordering::Equal => {
                s += a[i].1 * b[j].1;
                i += 1;
                j += 1;
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_genre_has_at_least_20_descriptions_and_a_test_split() {
        let (train, test) = descriptions();
        for g in Genre::ALL {
            let tr = train.iter().filter(|d| d.genre == g).count();
            let te = test.iter().filter(|d| d.genre == g).count();
            assert!(tr + te >= 20, "{g}: {tr}+{te}");
            assert!(te >= 4, "{g}: test {te}");
        }
        // No test text is also a training text (the split would be meaningless).
        for t in &test {
            assert!(!train.iter().any(|d| d.text == t.text), "{}", t.text);
        }
    }

    #[test]
    fn held_out_accuracy_at_least_90_percent() {
        let (train, test) = descriptions();
        let model = GenreClassifier::train(&train);
        let acc = model.accuracy(&test);
        let train_acc = model.accuracy(&train);
        let wrong: Vec<_> = test
            .iter()
            .filter_map(|d| {
                let c = model.classify(&d.text);
                (c.genre != Some(d.genre))
                    .then(|| format!("{} -> {:?}: {}", d.genre, c.genre, d.text))
            })
            .collect();
        println!(
            "genre classifier: held-out accuracy {:.1}% ({} texts), train {:.1}%; misses: {wrong:#?}",
            acc * 100.0,
            test.len(),
            train_acc * 100.0
        );
        assert!(acc >= 0.90, "held-out accuracy {acc}");
    }

    #[test]
    fn issue_examples() {
        assert_eq!(classify("sharp robotic hits").genre, Some(Genre::Popping));
        assert_eq!(
            classify("graceful Dai folk dance with flowing arms").genre,
            Some(Genre::Dai)
        );
        assert_eq!(classify("k-pop").genre, Some(Genre::Korean));
        assert_eq!(classify("some hip-hop please").genre, Some(Genre::Hiphop));
        let c = classify("peacock wings and bent wrists");
        assert_eq!(c.genre, Some(Genre::Dai));
        assert!(c.confidence > 0.3 && c.confidence <= 1.0);
    }

    #[test]
    fn unrelated_text_is_no_match_with_closest_genres() {
        for text in [
            "",
            "   ",
            "the quarterly tax report is due",
            "zxqv wprtk",
            "1234",
        ] {
            let c = classify(text);
            assert_eq!(c.genre, None, "{text:?} -> {c:?}");
            assert_eq!(c.closest(3).len(), 3);
            assert_eq!(c.ranked.len(), N_GENRES);
        }
    }

    #[test]
    fn probabilities_are_a_distribution_sorted_best_first() {
        let c = classify("funky points and wrist rolls");
        assert_eq!(c.genre, Some(Genre::Locking));
        let s: f64 = c.ranked.iter().map(|r| r.1).sum();
        assert!((s - 1.0).abs() < 1e-9);
        assert!(c.ranked.windows(2).all(|w| w[0].1 >= w[1].1));
    }
}

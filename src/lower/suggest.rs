//! "Did you mean …?": the closest known name to a misspelt one.

/// Edit distance (insertions, deletions, substitutions, and swaps of neighbours), so that
/// `youngs_modulsu` is one edit from `youngs_modulus`.
pub fn distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let m = b.len();
    // Three rows of the dynamic programme: i - 2, i - 1 and i.
    let mut before: Vec<usize> = vec![0; m + 1];
    let mut last: Vec<usize> = (0..=m).collect();
    let mut row: Vec<usize> = vec![0; m + 1];
    for i in 1..=a.len() {
        row[0] = i;
        for j in 1..=m {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut v = (last[j] + 1).min(row[j - 1] + 1).min(last[j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                v = v.min(before[j - 2] + 1);
            }
            row[j] = v;
        }
        std::mem::swap(&mut before, &mut last);
        std::mem::swap(&mut last, &mut row);
    }
    last[m]
}

/// The candidate a user most likely meant by `word`, if any is close enough: within an
/// edit distance of a third of the word's length (at least 1, at most 3, so short words
/// do not match everything), or — for words of 3 or more characters — a candidate that
/// starts with the word (`youngs` → `youngs_modulus`). Case differences count as close
/// (`mpa` → `MPa`). Ties go to the candidate listed first, so the answer is deterministic.
pub fn did_you_mean<'a>(word: &str, candidates: &[&'a str]) -> Option<&'a str> {
    if word.is_empty() {
        return None;
    }
    let limit = (word.chars().count() / 3).clamp(1, 3);
    let mut best: Option<(usize, &'a str)> = None;
    for &c in candidates {
        if c == word {
            continue;
        }
        let score = if c.eq_ignore_ascii_case(word) {
            0
        } else if word.chars().count() >= 3 && c.starts_with(word) {
            1
        } else {
            // The distance is at least the difference in length: skip the work when that
            // alone is too far.
            if word.chars().count().abs_diff(c.chars().count()) > limit {
                continue;
            }
            let dist = distance(word, c);
            if dist > limit {
                continue;
            }
            dist + 1
        };
        if best.is_none_or(|(s, _)| score < s) {
            best = Some((score, c));
        }
    }
    best.map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggestions() {
        let keys = ["youngs_modulus", "poisson_ratio"];
        assert_eq!(did_you_mean("youngs", &keys), Some("youngs_modulus"));
        assert_eq!(
            did_you_mean("youngs_modulsu", &keys),
            Some("youngs_modulus")
        );
        assert_eq!(did_you_mean("poisson", &keys), Some("poisson_ratio"));
        assert_eq!(did_you_mean("density", &keys), None);
        assert_eq!(did_you_mean("mpa", &["MPa", "GPa"]), Some("MPa"));
        assert_eq!(did_you_mean("mmm", &["um", "mm", "cm", "m"]), Some("mm"));
        assert_eq!(distance("abc", "acb"), 1);
    }
}

//! Splitting a condition's subjects into two groups ("I", "II") by 2-means clustering of their
//! mean stance profiles, kept only when the silhouette score says the split is clear.

use serde::{Deserialize, Serialize};

/// The grouping decision for one condition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroupingOutcome {
    /// Condition.
    pub condition: String,
    /// Mean silhouette of the 2-means clustering (`None`: fewer than 3 subjects).
    pub silhouette: Option<f64>,
    /// The threshold it was compared with.
    pub threshold: f64,
    /// Whether the condition was split.
    pub split: bool,
    /// Subjects of group I (when split).
    pub group_i: Vec<String>,
    /// Subjects of group II (when split).
    pub group_ii: Vec<String>,
}

/// Fewest subjects in each group of a split.
pub const MIN_GROUP_SUBJECTS: usize = 2;

fn dist2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// 2-means (Lloyd) from the two most distant points; returns labels 0/1 (point 0's cluster is 0).
pub fn two_means(points: &[Vec<f64>]) -> Vec<usize> {
    let n = points.len();
    let (mut ia, mut ib, mut best) = (0, 0, -1.0);
    for i in 0..n {
        for j in i + 1..n {
            let d = dist2(&points[i], &points[j]);
            if d > best {
                (ia, ib, best) = (i, j, d);
            }
        }
    }
    let mut centres = [points[ia].clone(), points[ib].clone()];
    let mut labels = vec![0; n];
    for _ in 0..100 {
        let new: Vec<usize> = points
            .iter()
            .map(|p| usize::from(dist2(p, &centres[1]) < dist2(p, &centres[0])))
            .collect();
        let changed = new != labels;
        labels = new;
        for (k, centre) in centres.iter_mut().enumerate() {
            let members: Vec<&Vec<f64>> = points
                .iter()
                .zip(&labels)
                .filter(|(_, &l)| l == k)
                .map(|(p, _)| p)
                .collect();
            if members.is_empty() {
                continue;
            }
            for (d, c) in centre.iter_mut().enumerate() {
                *c = members.iter().map(|m| m[d]).sum::<f64>() / members.len() as f64;
            }
        }
        if !changed {
            break;
        }
    }
    if labels.first() == Some(&1) {
        for l in labels.iter_mut() {
            *l = 1 - *l;
        }
    }
    labels
}

/// Mean silhouette `(b − a)/max(a, b)` (0 for members of singleton clusters).
pub fn silhouette(points: &[Vec<f64>], labels: &[usize]) -> f64 {
    let n = points.len();
    let mut total = 0.0;
    for i in 0..n {
        let mut sums = [0.0, 0.0];
        let mut counts = [0usize, 0];
        for j in 0..n {
            if i != j {
                sums[labels[j]] += dist2(&points[i], &points[j]).sqrt();
                counts[labels[j]] += 1;
            }
        }
        let own = labels[i];
        if counts[own] == 0 || counts[1 - own] == 0 {
            continue;
        }
        let a = sums[own] / counts[own] as f64;
        let b = sums[1 - own] / counts[1 - own] as f64;
        total += (b - a) / a.max(b);
    }
    total / n as f64
}

/// Decides the split of one condition from its subjects' feature vectors (sorted by subject).
pub fn decide(
    condition: &str,
    subjects: &[String],
    features: &[Vec<f64>],
    threshold: f64,
) -> GroupingOutcome {
    let mut out = GroupingOutcome {
        condition: condition.into(),
        silhouette: None,
        threshold,
        split: false,
        group_i: vec![],
        group_ii: vec![],
    };
    if subjects.len() < 3 {
        return out;
    }
    let labels = two_means(features);
    let s = silhouette(features, &labels);
    out.silhouette = Some(s);
    // A group of one subject is that subject, not a group: each needs two.
    let smaller = labels
        .iter()
        .filter(|&&l| l == 1)
        .count()
        .min(labels.iter().filter(|&&l| l == 0).count());
    if s >= threshold && smaller >= MIN_GROUP_SUBJECTS {
        out.split = true;
        for (subj, l) in subjects.iter().zip(&labels) {
            if *l == 0 {
                &mut out.group_i
            } else {
                &mut out.group_ii
            }
            .push(subj.clone());
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clear_clusters_split_and_noise_does_not() {
        let pts = vec![
            vec![0.0, 0.0],
            vec![0.1, 0.0],
            vec![5.0, 5.0],
            vec![5.1, 4.9],
        ];
        let names: Vec<String> = ["A", "B", "C", "D"].iter().map(|s| s.to_string()).collect();
        let g = decide("1.2", &names, &pts, 0.5);
        assert!(g.split && g.silhouette.unwrap() > 0.9);
        assert_eq!(g.group_i, vec!["A", "B"]);
        assert_eq!(g.group_ii, vec!["C", "D"]);
        let line = vec![vec![0.0], vec![1.0], vec![2.0], vec![3.0], vec![4.0]];
        let names5: Vec<String> = (0..5).map(|i| i.to_string()).collect();
        let g = decide("2.2", &names5, &line, 0.5);
        assert!(!g.split, "{g:?}");
    }

    #[test]
    fn a_one_subject_group_is_no_split() {
        // Two subjects together and one far off: a clear silhouette, but group II would be one
        // subject.
        let pts = vec![vec![0.0], vec![0.1], vec![10.0]];
        let names: Vec<String> = ["A", "B", "C"].iter().map(|s| s.to_string()).collect();
        let g = decide("1.2", &names, &pts, 0.5);
        assert!(g.silhouette.unwrap() >= 0.5 && !g.split, "{g:?}");
    }

    #[test]
    fn silhouette_by_hand() {
        // Points 0, 1 | 10: a(0)=1, b(0)=10 → 0.9; a(1)=1, b(1)=9 → 8/9; singleton → 0.
        let pts = vec![vec![0.0], vec![1.0], vec![10.0]];
        let s = silhouette(&pts, &[0, 0, 1]);
        assert!((s - (0.9 + 8.0 / 9.0) / 3.0).abs() < 1e-12);
    }
}

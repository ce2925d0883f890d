//! Medians of `f64` samples, in `total_cmp` order, by selection rather than a full sort.
//!
//! Two are in use, and they differ for an even count `n`: [`upper_median`] is the element a
//! sort puts at `n / 2` (one of the samples, the upper of the middle pair), [`median`] the mean
//! of the middle pair (the textbook median). For an odd count they are the same element. Both
//! give, bit for bit, what sorting with `f64::total_cmp` and reading the middle gives
//! (`total_cmp` is a total order, so the element at a rank is one value), and both leave the
//! slice reordered.

/// The element at `v.len() / 2` in `total_cmp` order (for an even count the upper of the middle
/// pair), or `None` for an empty slice. `v` is left reordered.
///
/// ```
/// use girth::math::median::upper_median;
/// assert_eq!(upper_median(&mut [3.0, 1.0, 2.0]), Some(2.0));
/// assert_eq!(upper_median(&mut [4.0, 1.0, 2.0, 3.0]), Some(3.0));
/// assert_eq!(upper_median(&mut []), None);
/// ```
pub fn upper_median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mid = v.len() / 2;
    Some(*v.select_nth_unstable_by(mid, f64::total_cmp).1)
}

/// The median: the middle element in `total_cmp` order for an odd count, the mean of the middle
/// two for an even count, or `None` for an empty slice. `v` is left reordered.
///
/// ```
/// use girth::math::median::median;
/// assert_eq!(median(&mut [3.0, 1.0, 2.0]), Some(2.0));
/// assert_eq!(median(&mut [4.0, 1.0, 2.0, 3.0]), Some(2.5));
/// assert_eq!(median(&mut []), None);
/// ```
pub fn median(v: &mut [f64]) -> Option<f64> {
    let n = v.len();
    if n == 0 {
        return None;
    }
    let (below, &mut mid, _) = v.select_nth_unstable_by(n / 2, f64::total_cmp);
    Some(if n % 2 == 1 {
        mid
    } else {
        // Selection leaves the `n / 2` smaller elements below; the largest of them is the
        // element a sort puts at `n / 2 − 1`.
        let lower = below
            .iter()
            .copied()
            .max_by(f64::total_cmp)
            .expect("an even count of at least 2 leaves one below");
        0.5 * (lower + mid)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// What a full sort gives: the reference both are checked against.
    fn sorted(v: &[f64]) -> Vec<f64> {
        let mut s = v.to_vec();
        s.sort_by(f64::total_cmp);
        s
    }

    proptest! {
        /// Bit for bit the sorted slice's middle (and for `median`, the mean of the middle pair
        /// for an even count), with repeated values, signed zeros and infinities among them.
        #[test]
        fn medians_are_the_sorted_middle(
            v in proptest::collection::vec(
                prop_oneof![
                    -1e3f64..1e3,
                    Just(0.0),
                    Just(-0.0),
                    Just(1.5),
                    Just(f64::INFINITY),
                    Just(f64::NEG_INFINITY),
                ],
                1..60,
            )
        ) {
            let s = sorted(&v);
            let n = s.len();
            let up = upper_median(&mut v.clone()).unwrap();
            prop_assert_eq!(up.to_bits(), s[n / 2].to_bits());
            let m = median(&mut v.clone()).unwrap();
            let want = if n % 2 == 1 { s[n / 2] } else { 0.5 * (s[n / 2 - 1] + s[n / 2]) };
            prop_assert!(m.to_bits() == want.to_bits() || (m.is_nan() && want.is_nan()));
        }
    }

    #[test]
    fn the_two_differ_only_for_an_even_count() {
        assert_eq!(
            upper_median(&mut [5.0, 1.0, 3.0]),
            median(&mut [5.0, 1.0, 3.0])
        );
        assert_eq!(upper_median(&mut [1.0, 3.0]), Some(3.0));
        assert_eq!(median(&mut [1.0, 3.0]), Some(2.0));
        assert_eq!(upper_median(&mut [7.0]), Some(7.0));
        assert_eq!(median(&mut [7.0]), Some(7.0));
    }
}

//! Latency statistics in fixed memory.

/// Durations (s) in fixed memory, for the exit percentiles of a flight of
/// any length: log-spaced bins, 50 a decade (4.7 % wide) from 1 µs to
/// 10⁴ s, plus a zero bin; the count and the maximum are exact, a
/// percentile is its bin's geometric centre (within 2.4 % of the value).
/// (Every sample was kept before: 1.5 MB an hour of flight at 50 Hz.)
#[derive(Debug, Clone, PartialEq)]
pub struct Histogram {
    bins: Vec<u64>,
    count: u64,
    max: f64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self {
            bins: vec![0; 1 + Self::DECADES * Self::PER_DECADE + 1],
            count: 0,
            max: 0.0,
        }
    }
}

impl Histogram {
    const PER_DECADE: usize = 50;
    const DECADES: usize = 10;
    const LOW: f64 = 1e-6;

    /// Add one duration, s (negative and NaN count as 0).
    pub fn record(&mut self, x: f64) {
        let x = if x.is_finite() { x.max(0.0) } else { 0.0 };
        let i = if x < Self::LOW {
            0
        } else {
            let k = ((x / Self::LOW).log10() * Self::PER_DECADE as f64).floor() as usize;
            1 + k.min(Self::DECADES * Self::PER_DECADE)
        };
        self.bins[i] += 1;
        self.count += 1;
        self.max = self.max.max(x);
    }

    /// Samples recorded.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The `p` quantile (0–1), s; 0 when empty.
    pub fn percentile(&self, p: f64) -> f64 {
        if self.count == 0 {
            return 0.0;
        }
        let rank = ((self.count - 1) as f64 * p.clamp(0.0, 1.0)).round() as u64;
        let mut seen = 0;
        for (i, &n) in self.bins.iter().enumerate() {
            seen += n;
            if seen > rank {
                if i == 0 {
                    return 0.0;
                }
                let lo = Self::LOW * 10f64.powf((i - 1) as f64 / Self::PER_DECADE as f64);
                let centre = lo * 10f64.powf(0.5 / Self::PER_DECADE as f64);
                return centre.min(self.max);
            }
        }
        self.max
    }
}

/// (p50, p99, max, count) of a sample.
pub(super) fn percentiles(h: &Histogram) -> (f64, f64, f64, usize) {
    (
        h.percentile(0.5),
        h.percentile(0.99),
        h.max,
        h.count() as usize,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The histogram's percentiles are within its bin width of the exact
    /// ones over six decades of durations; count and max are exact; its
    /// memory does not grow with the samples.
    #[test]
    fn histogram_percentiles_match_the_sorted_samples() {
        let mut h = Histogram::default();
        let mut v = Vec::new();
        let mut x: u64 = 12345;
        for _ in 0..200_000 {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (x >> 11) as f64 / (1u64 << 53) as f64;
            let d = 1e-6 * 10f64.powf(6.0 * u);
            h.record(d);
            v.push(d);
        }
        let bins = h.bins.len();
        h.record(f64::NAN);
        h.record(-1.0);
        v.push(0.0);
        v.push(0.0);
        v.sort_by(|a, b| a.total_cmp(b));
        for p in [0.0, 0.01, 0.5, 0.95, 0.99, 1.0] {
            let exact = v[((v.len() - 1) as f64 * p).round() as usize];
            let got = h.percentile(p);
            assert!(
                (got - exact).abs() <= 0.03 * exact,
                "p{p}: {got} vs {exact}"
            );
        }
        assert_eq!(h.count(), 200_002);
        assert_eq!(h.max, v[v.len() - 1]);
        assert_eq!(h.bins.len(), bins);
        assert_eq!(Histogram::default().percentile(0.5), 0.0);
    }
}

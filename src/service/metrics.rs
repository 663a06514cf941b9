//! The metric types of the service and the shell: `prometheus-client`'s (the Prometheus project's
//! client), so that `/metrics` is one [`Registry`] built at startup and encoded by the library.
//!
//! Each part of the service owns its metric families and registers clones of them (they share
//! their atomics); counters that the code also reads (`Counter::get`) are handles into those
//! families. Values that are a state rather than a count (queue lengths, cache sizes, the
//! breaker) are read when `/metrics` is scraped, by a [`Collector`], through [`gauges`].
//!
//! Labels are typed: each label set is a struct (`#[derive(EncodeLabelSet)]`) of enums whose
//! values are a closed list ([`label_value!`](crate::label_value)), so no request can add a series.

use std::sync::atomic::{AtomicU64, Ordering};

pub use prometheus_client::collector::Collector;
pub use prometheus_client::encoding::{
    DescriptorEncoder, EncodeLabelSet, EncodeLabelValue, LabelValueEncoder,
};
pub use prometheus_client::metrics::counter::Counter;
pub use prometheus_client::metrics::family::Family;
pub use prometheus_client::metrics::gauge::Gauge;
pub use prometheus_client::metrics::histogram::Histogram;
pub use prometheus_client::registry::Registry;

/// The media type of [`encode`]'s text.
pub use prometheus_client::encoding::prometheus_text::CONTENT_TYPE;

/// Upper bounds (seconds) for request latencies: 100 µs to 60 s.
pub const LATENCY_BUCKETS: &[f64] = &[
    0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5,
    5.0, 10.0, 30.0, 60.0,
];

/// A histogram of latencies ([`LATENCY_BUCKETS`]).
pub fn latency_histogram() -> Histogram {
    Histogram::new(LATENCY_BUCKETS.iter().copied())
}

/// The family of latency histograms by `L` ([`LATENCY_BUCKETS`]).
pub type HistogramFamily<L> = Family<L, Histogram, fn() -> Histogram>;

/// A family of histograms with the bounds `make` gives each series.
pub fn histogram_family<L>(make: fn() -> Histogram) -> HistogramFamily<L>
where
    L: Clone + std::hash::Hash + Eq,
{
    Family::new_with_constructor(make)
}

/// A family of counters with a series for each of `labels` from the start (at zero), so that a
/// rate over one of them is defined before its first event.
pub fn counter_family<L>(labels: impl IntoIterator<Item = L>) -> Family<L, Counter>
where
    L: Clone + std::hash::Hash + Eq,
{
    let family = Family::default();
    for l in labels {
        drop(family.get_or_create(&l));
    }
    family
}

/// Writes `registry` in the Prometheus text format (version 0.0.4; [`CONTENT_TYPE`]).
pub fn encode(registry: &Registry, out: &mut String) {
    // writing to a String cannot fail; a collector's error would only cut the text short
    if let Err(e) = prometheus_client::encoding::prometheus_text::encode(out, registry) {
        tracing::error!(error = %e, "encoding the metrics failed");
    }
}

/// Implements [`EncodeLabelValue`] for an enum of label values by its `name()`.
#[macro_export]
macro_rules! label_value {
    ($($t:ty),* $(,)?) => {$(
        impl $crate::service::metrics::EncodeLabelValue for $t {
            fn encode(
                &self,
                encoder: &mut $crate::service::metrics::LabelValueEncoder<'_>,
            ) -> Result<(), std::fmt::Error> {
                std::fmt::Write::write_str(encoder, self.name())
            }
        }
    )*};
}

/// Gauges read at scrape time, for a [`Collector`].
pub mod gauges {
    use prometheus_client::encoding::{DescriptorEncoder, EncodeLabelSet, EncodeMetric};
    use prometheus_client::metrics::gauge::ConstGauge;
    use prometheus_client::metrics::MetricType;

    /// One gauge without labels.
    pub fn one(
        encoder: &mut DescriptorEncoder<'_>,
        name: &str,
        help: &str,
        value: u64,
    ) -> Result<(), std::fmt::Error> {
        let m = encoder.encode_descriptor(name, help, None, MetricType::Gauge)?;
        ConstGauge::new(value).encode(m)
    }

    /// A gauge family: one series per label set.
    pub fn family<L: EncodeLabelSet>(
        encoder: &mut DescriptorEncoder<'_>,
        name: &str,
        help: &str,
        series: impl IntoIterator<Item = (L, u64)>,
    ) -> Result<(), std::fmt::Error> {
        let mut m = encoder.encode_descriptor(name, help, None, MetricType::Gauge)?;
        for (labels, value) in series {
            ConstGauge::new(value).encode(m.encode_family(&labels)?)?;
        }
        Ok(())
    }
}

/// The count and the sum of durations, for a mean (not exposed: the retry estimate reads it).
#[derive(Debug, Default)]
pub struct Durations {
    count: AtomicU64,
    /// In nanoseconds (an integer, so that adding is one atomic operation).
    sum_nanos: AtomicU64,
}

impl Durations {
    /// Records `seconds` (negative and NaN values count as zero).
    pub fn observe(&self, seconds: f64) {
        let s = if seconds.is_finite() && seconds > 0.0 {
            seconds
        } else {
            0.0
        };
        self.count.fetch_add(1, Ordering::Relaxed);
        self.sum_nanos
            .fetch_add((s * 1e9).min(u64::MAX as f64) as u64, Ordering::Relaxed);
    }

    pub fn count(&self) -> u64 {
        self.count.load(Ordering::Relaxed)
    }

    /// The sum of the observations (seconds).
    pub fn sum(&self) -> f64 {
        self.sum_nanos.load(Ordering::Relaxed) as f64 / 1e9
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
    enum Colour {
        Red,
        Blue,
    }

    impl Colour {
        fn name(self) -> &'static str {
            match self {
                Colour::Red => "red",
                Colour::Blue => "blue",
            }
        }
    }

    crate::label_value!(Colour);

    #[derive(Debug, Clone, PartialEq, Eq, Hash, EncodeLabelSet)]
    struct Labels {
        colour: Colour,
    }

    #[test]
    fn families_are_encoded_with_their_names_labels_and_buckets() {
        let mut registry = Registry::default();
        let count = counter_family([Colour::Red, Colour::Blue].map(|colour| Labels { colour }));
        registry.register("x", "Things", count.clone());
        static B: &[f64] = &[1.0, 2.0];
        let h = histogram_family::<Labels>(|| Histogram::new(B.iter().copied()));
        registry.register("x_seconds", "Times", h.clone());
        count
            .get_or_create(&Labels {
                colour: Colour::Red,
            })
            .inc();
        let red = h.get_or_create_owned(&Labels {
            colour: Colour::Red,
        });
        for v in [0.5, 1.0, 1.5, 3.0] {
            red.observe(v);
        }
        let mut out = String::new();
        encode(&registry, &mut out);
        assert!(out.contains("# TYPE x_total counter\n"), "{out}");
        assert!(out.contains("x_total{colour=\"red\"} 1\n"), "{out}");
        assert!(out.contains("x_total{colour=\"blue\"} 0\n"), "{out}");
        assert!(
            out.contains("x_seconds_bucket{colour=\"red\",le=\"1\"} 2\n"),
            "{out}"
        );
        assert!(
            out.contains("x_seconds_bucket{colour=\"red\",le=\"2\"} 3\n"),
            "{out}"
        );
        assert!(
            out.contains("x_seconds_bucket{colour=\"red\",le=\"+Inf\"} 4\n"),
            "{out}"
        );
        assert!(out.contains("x_seconds_count{colour=\"red\"} 4\n"), "{out}");
        assert!(out.contains("x_seconds_sum{colour=\"red\"} 6"), "{out}");
        assert!(!out.contains("# EOF"), "{out}");
    }

    #[test]
    fn durations_average() {
        let d = Durations::default();
        d.observe(0.5);
        d.observe(-1.0);
        d.observe(1.5);
        assert_eq!(d.count(), 3);
        assert!((d.sum() - 2.0).abs() < 1e-9);
    }
}

//! A log read on its own thread: decoding the input (decompressing MCAP
//! chunks, parsing CSV floats) runs beside the solver and the chains
//! instead of before each sample.
//!
//! Items go over in batches of [`BATCH`], and emptied batches come back to
//! be filled again, so a sample's buffers are allocated once per slot, not
//! once per sample. Items and the error that ends a log arrive in file
//! order, and the end is said explicitly: a thread that stops without
//! saying so (a panic) is an error, never a short log. Dropped early, the
//! thread stops at its next batch.

use abins_sensor_model::{ArraySample, SampleSource};
use std::sync::mpsc::{Receiver, SyncSender, TryRecvError};
use std::thread::JoinHandle;

/// Items per batch handed from the reading thread.
pub(crate) const BATCH: usize = 4096;

/// Batches filled ahead of the consumer.
const QUEUED: usize = 4;

/// What went wrong reading ahead: the source's own error, or the thread
/// ended without saying why.
#[derive(Debug, thiserror::Error)]
pub enum ReadAheadError<E: std::error::Error + 'static> {
    /// The source failed here (after the items before it).
    #[error(transparent)]
    Source(E),
    /// The reading thread panicked before the end of the log.
    #[error("the {0} thread stopped before the end of the log (it panicked)")]
    Stopped(&'static str),
}

/// A filled batch: the items, how many of them are filled, and how the
/// log ended after them (`None`: more follow).
type Filled<T, E> = (Vec<T>, usize, Option<Result<(), E>>);

/// `read` run on `source` in its own thread, consumed item by item.
pub(crate) struct ReadAhead<S, T, E: std::error::Error + 'static> {
    name: &'static str,
    filled: Option<Receiver<Filled<T, E>>>,
    empty: SyncSender<Vec<T>>,
    batch: Vec<T>,
    next: usize,
    len: usize,
    end: Option<Result<(), E>>,
    thread: Option<JoinHandle<S>>,
}

impl<S, T, E> ReadAhead<S, T, E>
where
    S: Send + 'static,
    T: Default + Send + 'static,
    E: std::error::Error + Send + 'static,
{
    /// Start a thread called `name` that fills items with `read(source,
    /// item)` (`Ok(false)`: the end) until the end, an error, or the
    /// consumer's drop.
    pub(crate) fn start(
        name: &'static str,
        mut source: S,
        mut read: impl FnMut(&mut S, &mut T) -> Result<bool, E> + Send + 'static,
    ) -> std::io::Result<Self> {
        let (filled_tx, filled_rx) = std::sync::mpsc::sync_channel::<Filled<T, E>>(QUEUED);
        let (empty_tx, empty_rx) = std::sync::mpsc::sync_channel::<Vec<T>>(QUEUED + 2);
        let thread = std::thread::Builder::new().name(name.into()).spawn(move || {
            loop {
                let mut batch = match empty_rx.try_recv() {
                    Ok(batch) => batch,
                    Err(TryRecvError::Empty | TryRecvError::Disconnected) => (0..BATCH).map(|_| T::default()).collect(),
                };
                let mut n = 0;
                let mut end = None;
                while n < batch.len() {
                    match read(&mut source, &mut batch[n]) {
                        Ok(true) => n += 1,
                        Ok(false) => {
                            end = Some(Ok(()));
                            break;
                        }
                        Err(e) => {
                            end = Some(Err(e));
                            break;
                        }
                    }
                }
                let last = end.is_some();
                if filled_tx.send((batch, n, end)).is_err() || last {
                    return source;
                }
            }
        })?;
        Ok(ReadAhead {
            name,
            filled: Some(filled_rx),
            empty: empty_tx,
            batch: Vec::new(),
            next: 0,
            len: 0,
            end: None,
            thread: Some(thread),
        })
    }

    /// Swap the next item into `out` (its old value goes back to be
    /// refilled); `Ok(false)` at the end of the log.
    pub(crate) fn next_into(&mut self, out: &mut T) -> Result<bool, ReadAheadError<E>> {
        loop {
            if self.next < self.len {
                std::mem::swap(out, &mut self.batch[self.next]);
                self.next += 1;
                return Ok(true);
            }
            if let Some(end) = self.end.take() {
                self.filled = None;
                return end.map(|()| false).map_err(ReadAheadError::Source);
            }
            let Some(filled) = self.filled.as_ref() else {
                return Ok(false);
            };
            if !self.batch.is_empty() {
                // Full means the reader has enough spare batches: drop this one.
                let _ = self.empty.try_send(std::mem::take(&mut self.batch));
            }
            match filled.recv() {
                Ok((batch, len, end)) => {
                    (self.batch, self.len, self.next, self.end) = (batch, len, 0, end);
                }
                Err(_) => {
                    self.filled = None;
                    return Err(ReadAheadError::Stopped(self.name));
                }
            }
        }
    }

    /// The source back, once the log has been read to its end (or its
    /// error); `None` if the thread panicked.
    pub(crate) fn into_source(mut self) -> Option<S> {
        drop(self.filled.take());
        self.thread.take()?.join().ok()
    }
}

impl<S, T, E: std::error::Error + 'static> Drop for ReadAhead<S, T, E> {
    fn drop(&mut self) {
        drop(self.filled.take());
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A [`SampleSource`] read ahead on its own thread, itself a sample source.
pub(crate) type SamplesAhead<S> = ReadAhead<S, ArraySample, <S as SampleSource>::Error>;

/// Read `source` ahead on a thread named `name`.
pub(crate) fn samples_ahead<S: SampleSource + Send + 'static>(
    name: &'static str,
    source: S,
) -> std::io::Result<SamplesAhead<S>> {
    ReadAhead::start(name, source, |s: &mut S, out: &mut ArraySample| s.next_into(out))
}

impl<S: SampleSource + Send + 'static> SampleSource for SamplesAhead<S> {
    type Error = ReadAheadError<S::Error>;
    fn next_into(&mut self, out: &mut ArraySample) -> Result<bool, Self::Error> {
        ReadAhead::next_into(self, out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("bad item {0}")]
    struct Bad(u32);

    /// Counts to `n`, then fails with `Bad` if `fail`.
    fn counter(n: u32, fail: bool) -> ReadAhead<u32, u32, Bad> {
        ReadAhead::start("test-reader", 0u32, move |k: &mut u32, out: &mut u32| {
            if *k == n {
                return if fail { Err(Bad(n)) } else { Ok(false) };
            }
            *k += 1;
            *out = *k;
            Ok(true)
        })
        .unwrap()
    }

    #[test]
    fn regress_items_arrive_in_order_then_the_end_or_the_error() {
        for n in [0, 1, BATCH as u32 - 1, BATCH as u32, 3 * BATCH as u32 + 7] {
            for fail in [false, true] {
                let mut r = counter(n, fail);
                let mut got = Vec::new();
                let mut item = 0;
                let end = loop {
                    match r.next_into(&mut item) {
                        Ok(true) => got.push(item),
                        other => break other,
                    }
                };
                assert_eq!(got, (1..=n).collect::<Vec<_>>());
                match (fail, end) {
                    (false, Ok(false)) => {}
                    (true, Err(ReadAheadError::Source(Bad(k)))) => assert_eq!(k, n),
                    (_, other) => panic!("n = {n}, fail = {fail}: {other:?}"),
                }
                // After the end: the end again, and the source back.
                assert!(matches!(r.next_into(&mut item), Ok(false)));
                assert_eq!(r.into_source(), Some(n));
            }
        }
    }

    #[test]
    fn regress_a_panicking_reader_is_an_error_not_a_short_log() {
        let mut r: ReadAhead<u32, u32, Bad> = ReadAhead::start("test-reader", 0u32, |k: &mut u32, out: &mut u32| {
            *k += 1;
            assert!(*k < 10, "reader gives up");
            *out = *k;
            Ok(true)
        })
        .unwrap();
        let mut item = 0;
        let err = loop {
            match r.next_into(&mut item) {
                Ok(true) => {}
                Ok(false) => panic!("a panic read as the end of the log"),
                Err(e) => break e,
            }
        };
        assert!(err.to_string().contains("test-reader thread stopped"), "{err}");
    }

    #[test]
    fn regress_dropped_early_the_thread_stops() {
        // An endless source: drop must not hang.
        let mut r: ReadAhead<u32, u32, Bad> = ReadAhead::start("test-reader", 0u32, |k: &mut u32, out: &mut u32| {
            *k = k.wrapping_add(1);
            *out = *k;
            Ok(true)
        })
        .unwrap();
        let mut item = 0;
        assert!(r.next_into(&mut item).unwrap());
        drop(r);
    }
}

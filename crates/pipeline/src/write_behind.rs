//! An output written on its own thread: formatting floats as text (the
//! larger part of writing a CSV) runs beside the chains instead of after
//! each sample. The mirror of [`crate::read_ahead`].
//!
//! Items go over in batches of [`BATCH`]; emptied batches come back to be
//! filled again, so a long run allocates a handful of batches, not one per
//! [`BATCH`] items. An error of the writer comes back at the next full
//! batch or at [`WriteBehind::finish`]; dropped unfinished, the thread
//! writes what is queued and stops, and the writer is dropped with it (an
//! uncommitted output removes itself).

use crate::PipelineError;
use crate::read_ahead::BATCH;
use std::sync::mpsc::{Receiver, SyncSender};
use std::thread::JoinHandle;

/// Full batches queued for the writer.
const QUEUED: usize = 4;

/// `write` applied to every pushed item, in order, on a thread of its own.
pub struct WriteBehind<W, T> {
    name: &'static str,
    batch: Vec<T>,
    full: Option<SyncSender<Vec<T>>>,
    empty: Receiver<Vec<T>>,
    thread: Option<JoinHandle<Result<W, PipelineError>>>,
}

impl<W, T> std::fmt::Debug for WriteBehind<W, T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WriteBehind").field("name", &self.name).field("pending", &self.batch.len()).finish()
    }
}

impl<W, T> WriteBehind<W, T>
where
    W: Send + 'static,
    T: Send + 'static,
{
    /// Start a thread called `name` that hands `writer` each item to
    /// `write`, until the first error or the end.
    pub(crate) fn start<E>(
        name: &'static str,
        mut writer: W,
        mut write: impl FnMut(&mut W, &T) -> Result<(), E> + Send + 'static,
    ) -> Result<Self, PipelineError>
    where
        PipelineError: From<E>,
    {
        let (full, batches) = std::sync::mpsc::sync_channel::<Vec<T>>(QUEUED);
        let (emptied, empty) = std::sync::mpsc::sync_channel::<Vec<T>>(QUEUED + 1);
        let thread = std::thread::Builder::new()
            .name(name.into())
            .spawn(move || {
                for mut batch in batches {
                    for item in &batch {
                        write(&mut writer, item)?;
                    }
                    batch.clear();
                    // Full (the producer keeps enough) or gone: either way
                    // the batch is simply freed.
                    let _ = emptied.try_send(batch);
                }
                Ok(writer)
            })
            .map_err(|e| PipelineError::Data(format!("starting the {name} thread: {e}")))?;
        Ok(WriteBehind { name, batch: Vec::with_capacity(BATCH), full: Some(full), empty, thread: Some(thread) })
    }

    /// Queue `item`; a full batch goes to the thread.
    pub(crate) fn push(&mut self, item: T) -> Result<(), PipelineError> {
        self.batch.push(item);
        if self.batch.len() < BATCH {
            return Ok(());
        }
        let next = self.empty.try_recv().unwrap_or_else(|_| Vec::with_capacity(BATCH));
        let batch = std::mem::replace(&mut self.batch, next);
        if self.full.as_ref().is_some_and(|f| f.send(batch).is_ok()) { Ok(()) } else { self.stopped_early() }
    }

    /// Send what is queued, wait for the thread, and return the writer.
    pub(crate) fn finish(mut self) -> Result<W, PipelineError> {
        let last = std::mem::take(&mut self.batch);
        if !last.is_empty() && self.full.as_ref().is_none_or(|f| f.send(last).is_err()) {
            return self.stopped_early();
        }
        self.join()
    }

    /// The thread took no more: its error says why.
    fn stopped_early<R>(&mut self) -> Result<R, PipelineError> {
        self.join()?;
        Err(PipelineError::Data(format!("the {} thread stopped early", self.name)))
    }

    fn join(&mut self) -> Result<W, PipelineError> {
        drop(self.full.take());
        let name = self.name;
        let thread = self.thread.take().ok_or_else(|| PipelineError::Data(format!("the {name} thread is gone")))?;
        thread.join().map_err(|_| PipelineError::Data(format!("the {name} thread panicked")))?
    }
}

impl<W, T> Drop for WriteBehind<W, T> {
    fn drop(&mut self) {
        drop(self.full.take());
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every item arrives once and in order, across full batches and a
    /// part-filled last one.
    #[test]
    fn every_item_in_order() {
        let n = 3 * BATCH + 17;
        let mut w = WriteBehind::start("test-writer", Vec::new(), |out: &mut Vec<usize>, k: &usize| {
            out.push(*k);
            Ok::<_, PipelineError>(())
        })
        .unwrap();
        (0..n).for_each(|k| w.push(k).unwrap());
        assert_eq!(w.finish().unwrap(), (0..n).collect::<Vec<_>>());
    }

    /// The writer's error comes back (at a later push or at the finish),
    /// never a silent success.
    #[test]
    fn the_writers_error_comes_back() {
        let mut w = WriteBehind::start("test-writer", (), |_: &mut (), k: &usize| {
            if *k == 5 { Err(PipelineError::Data("item 5 is bad".into())) } else { Ok(()) }
        })
        .unwrap();
        let mut error = None;
        for k in 0..10 * BATCH {
            if let Err(e) = w.push(k) {
                error = Some(e);
                break;
            }
        }
        let error = match error {
            Some(e) => e,
            None => w.finish().unwrap_err(),
        };
        assert!(error.to_string().contains("item 5 is bad"), "{error}");
    }
}

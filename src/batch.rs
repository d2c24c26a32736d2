//! Many stills in one command (geometry.md §12): reading and decoding one file, correcting the one
//! before it on the GPU and encoding earlier ones all happen at once, on threads joined by
//! queues of one item, so memory holds at most a few decoded pictures whatever the
//! length of the batch.
//!
//! The caller's thread runs the middle stage (the GPU work), which is where a
//! [`Remapper`](crate::Remapper) lives; the reader and the writers run on threads of their own. A file that fails
//! at any stage is reported once and the others go on.

use std::path::{Path, PathBuf};
use std::sync::mpsc;

use crate::decode;
use crate::Error;

/// One file of a batch: where it is read and where its result is written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Job {
    /// The input picture.
    pub input: PathBuf,
    /// Its output, in the output folder under the input's file name.
    pub output: PathBuf,
}

/// The jobs of `inputs` written into `folder`, each under its input's file name, or for each
/// input the reason it cannot be: standard input has no name to write under, and two inputs of
/// the same name would write the same file (the first keeps it).
pub fn jobs(inputs: &[PathBuf], folder: &Path) -> Vec<Result<Job, Error>> {
    let mut taken: Vec<&std::ffi::OsStr> = Vec::new();
    inputs
        .iter()
        .map(|input| {
            if decode::is_stdin(input) {
                return Err(Error::Unsupported(
                    "standard input (-) has no file name to be written under in a folder; correct it on its own with -o FILE".into(),
                ));
            }
            let name = input.file_name().ok_or_else(|| {
                Error::Unsupported(format!("{} names no file to be written under in a folder", input.display()))
            })?;
            if taken.contains(&name) {
                return Err(Error::Unsupported(format!(
                    "{} has the name of an earlier input, whose output {} would be overwritten",
                    input.display(),
                    folder.join(name).display()
                )));
            }
            taken.push(name);
            Ok(Job { input: input.clone(), output: folder.join(name) })
        })
        .collect()
}

/// Writer threads: encoding (JPEG above all) is the slowest stage of a still, so two files are
/// encoded at once.
const WRITERS: usize = 2;

/// Runs `read`, `work` and `write` over `items`, overlapped: `read` on a reader thread, `work` on
/// the calling thread, `write` on `WRITERS` writer threads, with one item waiting between
/// stages at most.
/// `done(i, result)` is called on the calling thread once for each item, in the order they
/// finish: `Ok` once its `write` succeeded, or the first stage's error. Returns when every item
/// is done.
pub fn pipeline<J, A, B, E>(
    items: &[J],
    read: impl Fn(&J) -> Result<A, E> + Sync,
    mut work: impl FnMut(&J, A) -> Result<B, E>,
    write: impl Fn(&J, B) -> Result<(), E> + Sync,
    mut done: impl FnMut(usize, Result<(), E>),
) where
    J: Sync,
    A: Send,
    B: Send,
    E: Send,
{
    let (read_tx, read_rx) = mpsc::sync_channel::<(usize, Result<A, E>)>(1);
    let (write_tx, write_rx) = mpsc::sync_channel::<(usize, B)>(1);
    let (done_tx, done_rx) = mpsc::channel::<(usize, Result<(), E>)>();
    let write_rx = std::sync::Mutex::new(write_rx);
    std::thread::scope(|s| {
        let read = &read;
        let write = &write;
        s.spawn(move || {
            for (i, item) in items.iter().enumerate() {
                if read_tx.send((i, read(item))).is_err() {
                    return;
                }
            }
        });
        let write_rx = &write_rx;
        for _ in 0..WRITERS {
            let done_tx = done_tx.clone();
            s.spawn(move || loop {
                let next = write_rx.lock().expect("not poisoned").recv();
                let Ok((i, out)) = next else { return };
                let _ = done_tx.send((i, write(&items[i], out)));
            });
        }
        drop(done_tx);
        for (i, input) in read_rx {
            match input.and_then(|a| work(&items[i], a)) {
                Ok(out) => {
                    if write_tx.send((i, out)).is_err() {
                        break;
                    }
                }
                Err(e) => done(i, Err(e)),
            }
            while let Ok((j, r)) = done_rx.try_recv() {
                done(j, r);
            }
        }
        drop(write_tx);
        for (j, r) in done_rx {
            done(j, r);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;
    use std::time::Duration;

    /// Every item is reported once, with the error of the stage that failed it, and the others
    /// are written.
    #[test]
    fn each_item_once_with_its_error() {
        let items: Vec<u32> = (0..20).collect();
        let written = Mutex::new(Vec::new());
        let mut seen = Vec::new();
        pipeline(
            &items,
            |&i| if i % 7 == 3 { Err(format!("read {i}")) } else { Ok(i * 10) },
            |&i, a| if i % 5 == 4 { Err(format!("work {i}")) } else { Ok(a + 1) },
            |&i, b| if i == 11 { Err(format!("write {i}")) } else { written.lock().unwrap().push(b); Ok(()) },
            |i, r| seen.push((i, r)),
        );
        seen.sort_by_key(|(i, _)| *i);
        assert_eq!(seen.len(), 20);
        for (i, r) in &seen {
            let i = *i as u32;
            let want = if i % 7 == 3 {
                Err(format!("read {i}"))
            } else if i % 5 == 4 {
                Err(format!("work {i}"))
            } else if i == 11 {
                Err(format!("write {i}"))
            } else {
                Ok(())
            };
            assert_eq!(r, &want, "item {i}");
        }
        let mut w = written.into_inner().unwrap();
        w.sort();
        let want: Vec<u32> = items.iter().filter(|&&i| i % 7 != 3 && i % 5 != 4 && i != 11).map(|i| i * 10 + 1).collect();
        assert_eq!(w, want);
    }

    /// The stages overlap: while the middle stage works on one item, the reader has already read
    /// the next (it never runs more than two items ahead, the queue's bound).
    #[test]
    fn stages_overlap_within_the_bound() {
        let items: Vec<usize> = (0..6).collect();
        let read_count = AtomicUsize::new(0);
        let mut ahead = Vec::new();
        pipeline(
            &items,
            |_| {
                read_count.fetch_add(1, Ordering::SeqCst);
                Ok::<_, ()>(())
            },
            |&i, ()| {
                std::thread::sleep(Duration::from_millis(30));
                ahead.push(read_count.load(Ordering::SeqCst) - (i + 1));
                Ok(())
            },
            |_, ()| Ok(()),
            |_, r| r.unwrap(),
        );
        // One item waiting in the queue and one being read: 1 or 2 ahead, except at the end.
        assert!(ahead[..4].iter().all(|&a| (1..=2).contains(&a)), "{ahead:?}");
    }

    /// Outputs go under the inputs' names; standard input and a repeated name are refused.
    #[test]
    fn jobs_name_outputs_and_refuse_clashes() {
        let inputs: Vec<PathBuf> = ["a/x.jpg", "b/y.png", "-", "c/x.jpg"].iter().map(PathBuf::from).collect();
        let j = jobs(&inputs, Path::new("out"));
        assert_eq!(j[0].as_ref().unwrap().output, PathBuf::from("out/x.jpg"));
        assert_eq!(j[1].as_ref().unwrap().output, PathBuf::from("out/y.png"));
        assert!(j[2].as_ref().unwrap_err().to_string().contains("standard input"));
        let e = j[3].as_ref().unwrap_err().to_string();
        assert!(e.contains("c/x.jpg") && e.contains("out/x.jpg"), "{e}");
    }
}

//! Frame sequences to PNG files with the stages overlapped.
//!
//! For frame k, [`FrameWriter`] fills the draw list on the calling thread and submits it
//! (render + copy into one of two read-back buffers) without waiting; then it reads back
//! frame k − 1 from the other buffer, so the GPU (on lavapipe: its rasteriser threads)
//! renders k while k − 1 is copied out. Labels and PNG encoding run on encoder threads,
//! frames being independent; images go back to the writer for reuse. At most
//! `encoders + 2` images exist at a time.

use std::path::PathBuf;
use std::sync::mpsc;
use std::thread::JoinHandle;

use crate::error::{RenderError, Result};
use crate::image::{Image, PngSpeed};
use crate::overlay::Overlay;
use crate::renderer::{Frame, Renderer};
use crate::tanks::TankScene;
use crate::vehicles::VehicleScene;

/// A frame submitted to the GPU and not yet read back.
struct InFlight {
    slot: usize,
    submission: wgpu::SubmissionIndex,
    labels: Overlay,
    path: PathBuf,
}

/// What an encoder thread does with one frame.
struct Job {
    image: Image,
    labels: Overlay,
    path: PathBuf,
}

/// Writes a sequence of frames to PNG files: rendering, read-back, labelling and PNG
/// encoding of successive frames overlap (see the module documentation). Get one from
/// [`Renderer::frame_writer`], push frames in order, then call [`FrameWriter::finish`]
/// (dropping it waits for the encoders too, but loses their errors).
///
/// Frames are encoded for speed (PNG `Up` filter, fastest deflate): 2-3× faster than
/// [`Image::write_png`], files about 1.4× (quadrotor view) to 2.5× (tanks) larger.
pub struct FrameWriter<'r> {
    renderer: &'r mut Renderer,
    jobs: Option<mpsc::SyncSender<Job>>,
    free: mpsc::Receiver<Image>,
    encoders: Vec<JoinHandle<Result<()>>>,
    in_flight: Option<InFlight>,
    next_slot: usize,
    queued: usize,
}

impl std::fmt::Debug for FrameWriter<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrameWriter")
            .field("encoders", &self.encoders.len())
            .field("queued", &self.queued)
            .finish_non_exhaustive()
    }
}

impl Renderer {
    /// A [`FrameWriter`] rendering with this renderer and encoding on `encoders` threads
    /// (at least 1; one per core suits a machine that does nothing else).
    pub fn frame_writer(&mut self, encoders: usize) -> FrameWriter<'_> {
        let encoders = encoders.max(1);
        let (jobs, rx) = mpsc::sync_channel::<Job>(encoders);
        let (free_tx, free) = mpsc::channel::<Image>();
        let rx = std::sync::Arc::new(std::sync::Mutex::new(rx));
        let threads = (0..encoders)
            .map(|_| {
                let rx = rx.clone();
                let free_tx = free_tx.clone();
                std::thread::spawn(move || -> Result<()> {
                    loop {
                        // The lock is held only to take the next job.
                        let job = match rx.lock() {
                            Ok(r) => r.recv(),
                            Err(_) => return Ok(()),
                        };
                        let Ok(Job {
                            mut image,
                            labels,
                            path,
                        }) = job
                        else {
                            return Ok(()); // the writer is done
                        };
                        labels.apply(&mut image);
                        image.write_png_with(&path, PngSpeed::Frames)?;
                        // The writer may be gone already; the image is then dropped.
                        let _ = free_tx.send(image);
                    }
                })
            })
            .collect();
        FrameWriter {
            renderer: self,
            jobs: Some(jobs),
            free,
            encoders: threads,
            in_flight: None,
            next_slot: 0,
            queued: 0,
        }
    }
}

impl FrameWriter<'_> {
    /// Renders `scene` as the next frame, written to `path` (PNG) in the background.
    pub fn push_vehicles(
        &mut self,
        scene: &VehicleScene<'_>,
        path: impl Into<PathBuf>,
    ) -> Result<()> {
        let frame = self.renderer.vehicle_frame(scene);
        self.push(frame, path.into())
    }

    /// Renders the vessels `scene` as the next frame, written to `path` (PNG) in the
    /// background.
    pub fn push_tanks(&mut self, scene: &TankScene, path: impl Into<PathBuf>) -> Result<()> {
        let frame = self.renderer.tank_frame(scene);
        self.push(frame, path.into())
    }

    fn push(&mut self, mut frame: Frame, path: PathBuf) -> Result<()> {
        let labels = std::mem::take(&mut frame.list.labels);
        let slot = self.next_slot;
        let submission = self.renderer.submit_frame(frame, slot)?;
        self.next_slot = 1 - slot;
        let next = InFlight {
            slot,
            submission,
            labels,
            path,
        };
        match self.in_flight.replace(next) {
            Some(previous) => self.collect(previous),
            None => Ok(()),
        }
    }

    /// Reads `f` back and hands it to the encoders.
    fn collect(&mut self, f: InFlight) -> Result<()> {
        let mut image = self.free.try_recv().unwrap_or_default();
        self.renderer
            .copy_out(f.slot, Some(f.submission), &mut image)?;
        let job = Job {
            image,
            labels: f.labels,
            path: f.path,
        };
        let sent = self.jobs.as_ref().is_some_and(|j| j.send(job).is_ok());
        if !sent {
            // Every encoder has stopped (each stops at its first error): report it.
            self.join()?;
            return Err(RenderError::Png("the PNG encoder threads stopped".into()));
        }
        self.queued += 1;
        Ok(())
    }

    /// Closes the job queue and waits for the encoders; the first error wins.
    fn join(&mut self) -> Result<()> {
        self.jobs = None;
        let mut result = Ok(());
        for t in self.encoders.drain(..) {
            let r = t
                .join()
                .unwrap_or_else(|_| Err(RenderError::Png("a PNG encoder thread panicked".into())));
            if result.is_ok() {
                result = r;
            }
        }
        result
    }

    /// Reads back the last frame, waits until every frame is written and returns how many
    /// were.
    pub fn finish(mut self) -> Result<usize> {
        if let Some(f) = self.in_flight.take() {
            self.collect(f)?;
        }
        self.join()?;
        Ok(self.queued)
    }
}

impl Drop for FrameWriter<'_> {
    fn drop(&mut self) {
        // Errors are only reported by `finish`.
        let _ = self.join();
    }
}

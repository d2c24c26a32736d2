//! Stage times: each stage of a frame waited for in turn on the host's clock and, where the
//! device has them, between GPU timestamps.

use super::*;
use std::sync::mpsc;

/// The features GPU stage times need: timestamps written between commands.
pub(super) const TIMESTAMPS: wgpu::Features =
    wgpu::Features::TIMESTAMP_QUERY.union(wgpu::Features::TIMESTAMP_QUERY_INSIDE_ENCODERS);

impl Remapper {
    /// [`Remapper::run`] with each stage waited for in turn and timed: upload (filling the
    /// upload buffers and copying them into the textures), compute, readback (copying out and
    /// reading the mapped output), in seconds, on the host's clock and, where the device has
    /// timestamps, on the GPU's (the GPU's share of each stage).
    pub fn run_timed(&self, plan: &Plan, inputs: &[&[u8]], outputs: &mut [&mut [u8]]) -> Result<Stages, Error> {
        let device = &self.ctx.device;
        let queue = &self.ctx.queue;
        let stamps = self.timestamps.as_ref();
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let wait = |index: wgpu::SubmissionIndex| -> Result<(), Error> {
            device
                .poll(wgpu::PollType::Wait { submission_index: Some(index), timeout: None })
                .map(|_| ())
                .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))
        };
        // Each stage's commands between two timestamps: 0-1 upload, 2-3 compute, 4-5 readback.
        let stage = |first: u32, encode: &dyn Fn(&mut wgpu::CommandEncoder)| {
            let mut enc = device.create_command_encoder(&Default::default());
            stamps.inspect(|t| enc.write_timestamp(&t.set, first));
            encode(&mut enc);
            stamps.inspect(|t| enc.write_timestamp(&t.set, first + 1));
            queue.submit([enc.finish()])
        };
        let clock = std::time::Instant::now();
        let fill = self.fill_all(plan, inputs)?;
        self.release(plan, fill);
        wait(stage(0, &|enc| self.encode_copy_in(plan, enc)))?;
        let uploaded = clock.elapsed().as_secs_f64();
        wait(stage(2, &|enc| self.encode_compute(plan, enc)))?;
        let computed = clock.elapsed().as_secs_f64();
        let index = stage(4, &|enc| self.encode_copy_out(plan, enc));
        *plan.last.lock().expect("plan lock") = Some(index.clone());
        let bands_ns = self.finish_timed(plan, Submitted(index), outputs, stamps)?;
        let done = clock.elapsed().as_secs_f64();
        let gpu = match stamps {
            Some(t) => {
                let ns = t.read(&self.ctx, 0..6)?;
                Some([ns[1] - ns[0], ns[3] - ns[2], ns[5] - ns[4] + bands_ns].map(|v| v.max(0.0) * 1e-9))
            }
            None => None,
        };
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(e.to_string()));
        }
        Ok(Stages { host: [uploaded, computed - uploaded, done - computed], gpu })
    }
}

/// The stage times of one frame from [`Remapper::run_timed`] (seconds): upload, compute,
/// readback.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stages {
    /// On the host's clock, each stage waited for in turn.
    pub host: [f64; 3],
    /// The GPU's own time for each stage's commands, from timestamps, where the device has them.
    pub gpu: Option<[f64; 3]>,
}

/// The first of the two timestamps around each band copy of a large texture.
pub(super) const BAND: u32 = 6;

/// A query set of GPU timestamps and the buffers to read it back.
pub(super) struct Timestamps {
    pub(super) set: wgpu::QuerySet,
    pub(super) resolve: wgpu::Buffer,
    pub(super) read: wgpu::Buffer,
    /// Nanoseconds a timestamp tick.
    pub(super) period: f64,
}

impl Timestamps {
    pub(super) fn new(ctx: &Context) -> Self {
        let count = BAND + 2;
        let size = u64::from(count) * 8;
        let buffer = |label, usage| {
            ctx.device.create_buffer(&wgpu::BufferDescriptor { label: Some(label), size, usage, mapped_at_creation: false })
        };
        Self {
            set: ctx.device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("stages"),
                ty: wgpu::QueryType::Timestamp,
                count,
            }),
            resolve: buffer("timestamps", wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC),
            read: buffer("timestamps read", wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST),
            period: f64::from(ctx.queue.get_timestamp_period()),
        }
    }

    /// The timestamps `range` (written and submitted before), in nanoseconds.
    pub(super) fn read(&self, ctx: &Context, range: std::ops::Range<u32>) -> Result<Vec<f64>, Error> {
        let len = u64::from(range.end - range.start) * 8;
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        enc.resolve_query_set(&self.set, range, &self.resolve, 0);
        enc.copy_buffer_to_buffer(&self.resolve, 0, &self.read, 0, len);
        let index = ctx.queue.submit([enc.finish()]);
        let slice = self.read.slice(..len);
        let (tx, rx) = mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        ctx.device
            .poll(wgpu::PollType::Wait { submission_index: Some(index), timeout: None })
            .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))?;
        rx.recv()
            .map_err(|_| Error::Gpu("reading timestamps: no answer".into()))?
            .map_err(|e| Error::Gpu(format!("reading timestamps: {e}")))?;
        let ticks: Vec<f64> = {
            let view = slice.get_mapped_range().map_err(|e| Error::Gpu(format!("reading timestamps: {e}")))?;
            view.chunks_exact(8)
                .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")) as f64 * self.period)
                .collect()
        };
        self.read.unmap();
        Ok(ticks)
    }
}

//! Moving frames in and out: filling the mapped upload buffers (or host memory for planes
//! larger than a buffer), the copies into the source textures, the compute passes, and reading
//! the output back without its padding.

use super::*;
use std::sync::mpsc;

impl Remapper {
    /// [`Remapper::submit`] in two steps, for a frame written row by row as it arrives (a
    /// stream reads its input straight into the upload buffers): waits until the plan's last
    /// frame is done with its upload buffers and maps them for writing. The [`Fill`] may go
    /// to another thread; [`Remapper::submit_filled`] queues it.
    pub fn fill_begin(&self, plan: &Plan) -> Result<Fill, Error> {
        let uploads: Vec<(&wgpu::Buffer, u64)> =
            plan.passes.iter().filter_map(|p| p.input.upload.as_ref().map(|b| (b, b.size()))).collect();
        let last = plan.last.lock().expect("plan lock").take();
        self.map_wait(&uploads, wgpu::MapMode::Write, last)?;
        // The Fill owns the mapped buffers from here (it unmaps them when dropped).
        let mut fill = Fill { planes: Vec::with_capacity(plan.passes.len()) };
        for pass in &plan.passes {
            let spec = pass.spec;
            let texture = &pass.input.texture;
            let (stride, rows) = match &pass.input.upload {
                Some(buffer) => (pass.input.stride as usize, Rows::Mapped { buffer: buffer.clone(), view: None }),
                None => {
                    let stride = texture.width() as usize * spec.format.texel_bytes();
                    let rows = pass.input.layer_rows * texture.depth_or_array_layers();
                    (stride, Rows::Host(vec![0; stride * rows as usize]))
                }
            };
            let (strips, layer_rows) = (pass.input.strips, pass.input.layer_rows as usize);
            fill.planes.push(FillPlane { spec, stride, layer_rows, rows, strips });
        }
        for plane in &mut fill.planes {
            if let Rows::Mapped { buffer, view } = &mut plane.rows {
                let mapped = buffer.slice(..).get_mapped_range_mut();
                *view = Some(mapped.map_err(|e| Error::Gpu(format!("writing the upload buffer: {e}")))?);
            }
        }
        Ok(fill)
    }
}

impl Remapper {
    /// Queues the frame written into `fill` (from [`Remapper::fill_begin`] on the same plan):
    /// the second half of [`Remapper::submit`].
    pub fn submit_filled(&self, plan: &Plan, fill: Fill) -> Result<Submitted, Error> {
        let scope = self.ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        self.release(plan, fill);
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        self.encode_copy_in(plan, &mut enc);
        self.encode_compute(plan, &mut enc);
        self.encode_copy_out(plan, &mut enc);
        let index = self.ctx.queue.submit([enc.finish()]);
        *plan.last.lock().expect("plan lock") = Some(index.clone());
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(e.to_string()));
        }
        Ok(Submitted(index))
    }
}

impl Remapper {
    /// [`Remapper::finish`]; with `stamps`, the GPU time of the band copies of large textures
    /// (ns), which come after the frame's submission.
    pub(super) fn finish_timed(
        &self,
        plan: &Plan,
        frame: Submitted,
        outputs: &mut [&mut [u8]],
        stamps: Option<&Timestamps>,
    ) -> Result<f64, Error> {
        assert_eq!(outputs.len(), plan.passes.len(), "one output a plane");
        for (pass, output) in plan.passes.iter().zip(outputs.iter()) {
            assert_eq!(output.len(), pass.spec.output_len(), "output plane size");
        }
        let scope = self.ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let whole: Vec<usize> = (0..plan.passes.len()).filter(|&i| plan.passes[i].whole()).collect();
        self.read_out(&plan.passes, &whole, 0, outputs, Some(frame.0))?;
        // Textures too large for one band: a copy, a wait and a read for each band.
        let mut bands_ns = 0.0;
        for (i, pass) in plan.passes.iter().enumerate().filter(|(_, p)| !p.whole()) {
            let Output::Texture { band_rows, .. } = pass.output else { unreachable!("buffers are whole") };
            let mut y0 = 0;
            while y0 < pass.spec.out_height {
                let mut enc = self.ctx.device.create_command_encoder(&Default::default());
                stamps.inspect(|t| enc.write_timestamp(&t.set, BAND));
                pass.copy_out(&mut enc, y0);
                stamps.inspect(|t| enc.write_timestamp(&t.set, BAND + 1));
                let index = self.ctx.queue.submit([enc.finish()]);
                self.read_out(&plan.passes, &[i], y0, outputs, Some(index))?;
                if let Some(t) = stamps {
                    let ns = t.read(&self.ctx, BAND..BAND + 2)?;
                    bands_ns += ns[1] - ns[0];
                }
                y0 += band_rows;
            }
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(e.to_string()));
        }
        Ok(bands_ns)
    }
}

impl Remapper {
    /// A [`Fill`] of the plan's planes from `inputs` (each [`PlaneSpec::input_len`] bytes).
    pub(super) fn fill_all(&self, plan: &Plan, inputs: &[&[u8]]) -> Result<Fill, Error> {
        assert_eq!(inputs.len(), plan.passes.len(), "one input a plane");
        let mut fill = self.fill_begin(plan)?;
        for (i, (pass, input)) in plan.passes.iter().zip(inputs).enumerate() {
            assert_eq!(input.len(), pass.spec.input_len(), "input plane size");
            fill.write_rows(i, 0, input);
        }
        Ok(fill)
    }
}

impl Remapper {
    /// Hands a filled frame to its textures: unmaps the upload buffers (copied at the head of
    /// the frame's commands) and writes the planes held on the host through the queue.
    pub(super) fn release(&self, plan: &Plan, mut fill: Fill) {
        assert_eq!(fill.planes.len(), plan.passes.len(), "a fill of this plan");
        for (pass, plane) in plan.passes.iter().zip(std::mem::take(&mut fill.planes)) {
            match plane.rows {
                Rows::Mapped { buffer, view } => {
                    assert!(Some(&buffer) == pass.input.upload.as_ref(), "a fill of this plan");
                    drop(view);
                    buffer.unmap();
                }
                Rows::Host(data) => {
                    let texture = &pass.input.texture;
                    self.ctx.queue.write_texture(
                        texture.as_image_copy(),
                        &data,
                        wgpu::TexelCopyBufferLayout {
                            offset: 0,
                            bytes_per_row: Some(plane.stride as u32),
                            rows_per_image: Some(pass.input.layer_rows),
                        },
                        texture.size(),
                    );
                }
            }
        }
    }
}

impl Remapper {
    /// The copies of the upload buffers into the source textures.
    pub(super) fn encode_copy_in(&self, plan: &Plan, enc: &mut wgpu::CommandEncoder) {
        for pass in &plan.passes {
            let Input { texture, upload: Some(upload), stride, layer_rows, .. } = &pass.input else { continue };
            enc.copy_buffer_to_texture(
                wgpu::TexelCopyBufferInfo {
                    buffer: upload,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(*stride),
                        rows_per_image: Some(*layer_rows),
                    },
                },
                texture.as_image_copy(),
                texture.size(),
            );
        }
    }
}

impl Remapper {
    /// The compute passes of all planes.
    pub(super) fn encode_compute(&self, plan: &Plan, enc: &mut wgpu::CommandEncoder) {
        for pass in &plan.passes {
            if let Some(taken) = &pass.rows_taken {
                enc.clear_buffer(taken, 0, None);
            }
            let mut cp = enc.begin_compute_pass(&Default::default());
            cp.set_pipeline(&self.pipeline_of(pass).pipeline);
            for (bind, groups) in &pass.dispatches {
                cp.set_bind_group(0, bind, &[]);
                cp.dispatch_workgroups(groups.0, groups.1, 1);
            }
            if let (false, Some(seam)) = (pass.seam_dispatches.is_empty(), &pass.shared.seam) {
                cp.set_pipeline(&self.pipeline(Kind::CachedSeam(pass.spec.format), pass.variant).pipeline);
                for (bind, offset) in &pass.seam_dispatches {
                    cp.set_bind_group(0, bind, &[]);
                    cp.dispatch_workgroups_indirect(&seam.args, *offset);
                }
            }
        }
    }
}

impl Remapper {
    /// The copies into the staging buffers of the planes read back whole.
    pub(super) fn encode_copy_out(&self, plan: &Plan, enc: &mut wgpu::CommandEncoder) {
        for pass in plan.passes.iter().filter(|p| p.whole()) {
            pass.copy_out(enc, 0);
        }
    }
}

impl Remapper {
    /// Maps the first `len` bytes of each of `buffers` for `mode` and waits until they are:
    /// for submission `after` (the last one that uses them), or for all work queued. Buffers
    /// that no queued work uses (a plan's first frame) are mapped at once, without waiting for
    /// the work queued before (the stream's map builds: benches/NOTES.md, step 35).
    pub(super) fn map_wait(
        &self,
        buffers: &[(&wgpu::Buffer, u64)],
        mode: wgpu::MapMode,
        after: Option<wgpu::SubmissionIndex>,
    ) -> Result<(), Error> {
        if buffers.is_empty() {
            return Ok(());
        }
        let (tx, rx) = mpsc::channel();
        for &(b, len) in buffers {
            let tx = tx.clone();
            b.slice(..len).map_async(mode, move |r| {
                let _ = tx.send(r);
            });
        }
        drop(tx);
        let device = &self.ctx.device;
        let poll_error = |e| Error::Gpu(format!("waiting for the GPU: {e}"));
        device.poll(wgpu::PollType::Poll).map_err(poll_error)?;
        let mut mapped = 0;
        while let Ok(r) = rx.try_recv() {
            r.map_err(|e| Error::Gpu(format!("mapping a buffer: {e}")))?;
            mapped += 1;
        }
        if mapped < buffers.len() {
            device.poll(wgpu::PollType::Wait { submission_index: after, timeout: None }).map_err(poll_error)?;
            for r in rx.iter() {
                r.map_err(|e| Error::Gpu(format!("mapping a buffer: {e}")))?;
            }
        }
        Ok(())
    }
}

impl Remapper {
    /// Maps the readback buffers of passes `which` (rows from `y0`), waits, and copies the
    /// pixels out without the row padding and the packing's slack.
    pub(super) fn read_out(
        &self,
        passes: &[Pass],
        which: &[usize],
        y0: u32,
        outputs: &mut [&mut [u8]],
        after: Option<wgpu::SubmissionIndex>,
    ) -> Result<(), Error> {
        if which.is_empty() {
            return Ok(());
        }
        let buffers: Vec<(&wgpu::Buffer, u64)> =
            which.iter().map(|&i| (passes[i].readback(), passes[i].mapped_len(y0))).collect();
        self.map_wait(&buffers, wgpu::MapMode::Read, after)?;
        for &i in which {
            let p = &passes[i];
            {
                let view = p
                    .readback()
                    .slice(..p.mapped_len(y0))
                    .get_mapped_range()
                    .map_err(|e| Error::Gpu(format!("reading the readback buffer: {e}")))?;
                let out = &mut *outputs[i];
                let line = (p.spec.out_width * p.spec.format.bytes_per_pixel()) as usize;
                let (stride, rows) = match p.output {
                    Output::Buffer { row, .. } => (row as usize, p.spec.out_height as usize),
                    Output::Texture { padded, band_rows, .. } => {
                        (padded as usize, band_rows.min(p.spec.out_height - y0) as usize)
                    }
                };
                let out = &mut out[y0 as usize * line..(y0 as usize + rows) * line];
                if stride == line {
                    out.copy_from_slice(&view[..out.len()]);
                } else {
                    for (dst, src) in out.chunks_exact_mut(line).zip(view.chunks(stride)) {
                        dst.copy_from_slice(&src[..line]);
                    }
                }
            }
            p.readback().unmap();
        }
        Ok(())
    }
}

/// A frame's source planes being written on the host ([`Remapper::fill_begin`]): each
/// plane's mapped upload buffer or, for a plane larger than the device's largest buffer, host
/// memory that goes to its texture through the queue. Dropped without being queued, it unmaps
/// its buffers.
pub struct Fill {
    pub(super) planes: Vec<FillPlane>,
}

pub(super) struct FillPlane {
    pub(super) spec: PlaneSpec,
    /// Bytes from the start of one row to the next.
    pub(super) stride: usize,
    /// Rows from one layer to the next.
    pub(super) layer_rows: usize,
    pub(super) rows: Rows,
    pub(super) strips: Option<Strips>,
}

pub(super) enum Rows {
    Mapped { buffer: wgpu::Buffer, view: Option<wgpu::BufferViewMut> },
    Host(Vec<u8>),
}

impl Fill {
    /// Writes rows `first..` of plane `plane` from `src`: whole rows in the plane's layout on
    /// the host (RGB is packed into words on the way).
    pub fn write_rows(&mut self, plane: usize, first: usize, src: &[u8]) {
        let p = &mut self.planes[plane];
        let line = p.spec.width as usize * p.spec.format.bytes_per_pixel() as usize;
        assert!(src.len() % line == 0 && first + src.len() / line <= p.spec.height as usize, "rows of the plane");
        // Rows as the texture holds them: RGB packed into words on the way; where the image is
        // in strips, each row in pieces, one a layer (row by row: strip by strip, reading each
        // row once a strip, was 1.05x the wall time of a stream).
        let bpp = p.spec.format.bytes_per_pixel() as usize;
        let (texel, px) = (p.spec.format.texel_bytes(), line / bpp);
        for (y, row) in (first..).zip(src.chunks_exact(line)) {
            let Some(strips) = p.strips else {
                p.put(y * p.stride, row);
                continue;
            };
            let (width, reach, texels) = (strips.width as usize, strips.reach as usize, strips.texels() as usize);
            for (lo, hi, first) in strips.pieces(px as u32) {
                let (lo, hi) = (lo as usize, hi as usize);
                for (s, x0) in (first as usize..).zip((lo..hi).step_by(width)) {
                    // Columns x0 - reach ..= x0 + w + reach, those outside the piece its first
                    // or last column (past its end only as far as the taps reach, hi + reach).
                    let at = (s * p.layer_rows + y) * p.stride;
                    // The margin's columns before x0 that lie in the piece.
                    let before = (x0 - lo).min(reach);
                    for i in 0..reach - before {
                        p.put(at + i * texel, &row[lo * bpp..(lo + 1) * bpp]);
                    }
                    let end = (x0 + width + reach + 1).min(hi);
                    p.put(at + (reach - before) * texel, &row[(x0 - before) * bpp..end * bpp]);
                    for i in end - x0 + reach..texels.min(hi - x0 + 2 * reach + 1) {
                        p.put(at + i * texel, &row[(hi - 1) * bpp..hi * bpp]);
                    }
                }
            }
        }
    }
}

impl FillPlane {
    /// Writes the pixels `src` (whole pixels of the plane's format) at byte `at` of the
    /// texture's rows.
    pub(super) fn put(&mut self, at: usize, src: &[u8]) {
        let len = src.len() / self.spec.format.bytes_per_pixel() as usize * self.spec.format.texel_bytes();
        let mut dst = match &mut self.rows {
            Rows::Mapped { view, .. } => view.as_mut().expect("mapped").slice(at..at + len),
            Rows::Host(data) => wgpu::WriteOnly::from_mut(&mut data[at..at + len]),
        };
        if self.spec.format == PlaneFormat::Rgb8 {
            crate::raster::rgb_to_rgba(dst, src);
        } else {
            dst.copy_from_slice(src);
        }
    }
}

impl Drop for Fill {
    fn drop(&mut self) {
        for plane in &mut self.planes {
            if let Rows::Mapped { buffer, view } = &mut plane.rows {
                view.take();
                buffer.unmap();
            }
        }
    }
}

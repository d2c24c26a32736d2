//! `defish correct`: stills, one or a folder at once.

use super::*;

pub(crate) fn correct(cli: &Cli, a: &CorrectArgs, log: &Log) -> anyhow::Result<()> {
    // Cheap checks first: the output's format, then the input's header against the device's
    // limit; decoding comes last.
    // `--dual FRONT BACK`: two files, one lens each (a GoPro Fusion pair), side by side; or
    // `--stereo LEFT RIGHT`, a stereo pair's two eyes.
    let pair = (a.dual.dual || a.dual.stereo) && a.inputs.len() == 2 && !a.output.is_dir();
    let folder = !pair && (a.inputs.len() > 1 || a.output.is_dir());
    if !folder && a.same_circle {
        return Err(usage("--same-circle is for a batch: several inputs, or -o naming a folder"));
    }
    if folder && decode::is_stdin(&a.output) {
        return Err(usage("several inputs are written into a folder: -o FOLDER, not standard output"));
    }
    if folder && a.format.is_some() {
        return Err(usage("in a folder each output keeps its input's format; --format is for -o -"));
    }
    if a.shard.is_some() && !folder {
        return Err(usage("--shard shares a batch's inputs: several inputs, or -o naming a folder"));
    }
    if !pair && a.inputs.len() > 1 && !a.output.is_dir() {
        return Err(usage(&format!("several inputs are written into a folder, and {} is not one (make it first)", a.output.display())));
    }
    let format = if folder { None } else { Some(output_format(&a.output, a.format)?) };
    // --lens-profile auto: each picture's own EXIF names its lens (read with the picture).
    let auto = (a.chain.lens_profile.as_deref() == Some("auto")).then(|| ChainArgs { lens_profile: None, ..a.chain.clone() });
    let (lens, view, sampling, dual) = a.dual.with(auto.as_ref().unwrap_or(&a.chain), &a.sampling, a.size)?;
    if auto.is_none() {
        say_lens(log, &lens);
    }
    let remapper = open_gpu(cli, log)?;
    let job = Correction {
        job: setup::Job { lens, view, circle: a.chain.circle, dual },
        auto: auto.as_ref(),
        sampling,
        jpeg_quality: a.jpeg_quality,
        same_circle: a.same_circle.then(Default::default),
        log,
    };
    if pair {
        if job.auto.is_some() {
            return Err(usage("--lens-profile auto reads one picture's EXIF; a pair takes its lenses from --calib or --circles"));
        }
        let read = job.read_pair(&a.inputs[0], &a.inputs[1], &a.output, format.expect("one output file has a format"))?;
        let done = job.render(&remapper, read)?;
        return job.write(done);
    }
    if !folder {
        let input = &a.inputs[0];
        let read = job.read(input, &a.output, format.expect("one output file has a format"))?;
        let done = job.render(&remapper, read)?;
        return job.write(done);
    }
    match a.shard {
        None => batch(&job, &remapper, &a.inputs, &a.output),
        Some((i, n)) => {
            let mine = shard(&a.inputs, i, n);
            log.say(|| format!("shard {i}/{n}: {} of {} inputs", mine.len(), a.inputs.len()));
            batch(&job, &remapper, &mine, &a.output)
        }
    }
}

/// A dual-fisheye lens's default field of view (geometry.md §11).
pub(crate) const DUAL_FOV: f64 = 190.0;

/// The largest still output side: pictures larger than one texture are done in tiles, so the
/// limit is what defish reads.
pub(crate) const MAX_STILL_SIDE: u32 = Budget::CPU.max_side;

/// What every file of a `correct` command shares: the lens, view and sampler, and the limits.
pub(crate) struct Correction<'a> {
    /// The lens, view, circle and dual pair, resolved for each picture.
    pub(crate) job: setup::Job,
    /// With --lens-profile auto: the lens options, whose profile each picture's EXIF names.
    pub(crate) auto: Option<&'a ChainArgs>,
    pub(crate) sampling: defish::Sampling,
    pub(crate) jpeg_quality: u8,
    /// With --same-circle: the circle found on the first picture that had one.
    pub(crate) same_circle: Option<std::sync::Mutex<Option<Circle>>>,
    pub(crate) log: &'a Log,
}

/// A picture read, with its mapping: the first stage of `correct`.
pub(crate) struct ReadPicture {
    pub(crate) img: image::DynamicImage,
    pub(crate) metadata: decode::Metadata,
    pub(crate) mapping: Mapping,
    pub(crate) output: PathBuf,
    pub(crate) format: image::ImageFormat,
}

/// A corrected picture, ready to be written.
pub(crate) struct Corrected {
    pub(crate) img: image::DynamicImage,
    pub(crate) encoding: still::Encoding,
    pub(crate) output: PathBuf,
    pub(crate) format: image::ImageFormat,
}

impl Correction<'_> {
    /// Reads `input` (header first, checked against the device and the output's format), decodes
    /// it and finds its mapping (detecting the circle where it is not given).
    pub(crate) fn read(&self, input: &std::path::Path, output: &std::path::Path, format: image::ImageFormat) -> anyhow::Result<ReadPicture> {
        let log = self.log;
        let encoded = decode::read(input, Budget::CPU)?;
        let (w, h) = (encoded.header.width, encoded.header.height);
        still::check_output(input, output, format, encoded.header.color)?;
        check_writable(output)?;
        let pixel_bytes = u64::from(encoded.header.color.bytes_per_pixel());
        let owned;
        let job = match self.auto {
            None => &self.job,
            Some(chain) => {
                let calib = chain.auto_profile(encoded.exif()?.as_deref(), &encoded.name, w, h)?;
                owned = setup::Job { lens: LensChoice::Calibrated { calib, fov_deg: chain.fov }, ..self.job.clone() };
                say_lens(log, &owned.lens);
                &owned
            }
        };
        // With the circles given (or calibrated lenses) everything is checked before the
        // decode; detection needs the pixels.
        let given = if job.detects() { None } else { Some(checked_mapping(job, job.given(), (w, h), pixel_bytes, output, format)?) };
        let (img, metadata) = encoded.decode_with_metadata()?;
        log.say(|| format!("read {} ({w}x{h}, {:?})", encoded.name, img.color()));
        self.finish(job, img, metadata, &encoded.name, given, output, format)
    }

    /// `correct --dual FRONT BACK` (or `--stereo LEFT RIGHT`): two files of one size, a lens
    /// each, read side by side as one frame (the first on the left); `--circles` gives each
    /// file's own circle.
    pub(crate) fn read_pair(&self, front: &std::path::Path, back: &std::path::Path, output: &std::path::Path, format: image::ImageFormat) -> anyhow::Result<ReadPicture> {
        let (f, b) = (decode::read(front, Budget::CPU)?, decode::read(back, Budget::CPU)?);
        let (w, h) = (f.header.width, f.header.height);
        if (b.header.width, b.header.height) != (w, h) {
            anyhow::bail!("the two files of a pair are one size: {} is {w}x{h}, {} is {}x{}", f.name, b.name, b.header.width, b.header.height);
        }
        check_size("the pair side by side", 2 * w, h, MAX_STILL_SIDE)?;
        still::check_output(front, output, format, f.header.color)?;
        still::check_output(back, output, format, b.header.color)?;
        check_writable(output)?;
        let (fi, metadata) = f.decode_with_metadata()?;
        let (bi, _) = b.decode_with_metadata()?;
        let img = side_by_side(&fi, &bi);
        let name = format!("{} + {}", f.name, b.name);
        self.log.say(|| format!("read {name} ({w}x{h} each, {:?})", img.color()));
        // Each file's circle in its own coordinates: the back one moves right by the front's width.
        let mut job = self.job.clone();
        if let Some((_, setup::DualLenses::Ideal(Some((_, back_circle))))) = &mut job.dual {
            back_circle.cx += f64::from(w);
        }
        self.finish(&job, img, metadata, &name, None, output, format)
    }

    /// The mapping of a decoded picture (`given` where it was made before the decode): the
    /// circles detected where needed, a dual pair's estimates made.
    #[allow(clippy::too_many_arguments)]
    fn finish(&self, job: &setup::Job, img: image::DynamicImage, metadata: decode::Metadata, name: &str, given: Option<Mapping>, output: &std::path::Path, format: image::ImageFormat) -> anyhow::Result<ReadPicture> {
        let log = self.log;
        let (w, h) = (img.width(), img.height());
        let pixel_bytes = u64::from(img.color().bytes_per_pixel());
        let mapping_for = |circles: setup::Circles| checked_mapping(job, circles, (w, h), pixel_bytes, output, format);
        let given = match given {
            Some(m) => Some(m),
            None if !job.detects() => Some(mapping_for(job.given())?),
            None => None,
        };
        let mut mapping = match given {
            Some(m) => m,
            None if job.dual.is_some() => {
                let (f, b) = find_circles(&img, name, log)?;
                mapping_for(setup::Circles::Two(f, b))?
            }
            None => {
                let known = self.same_circle.as_ref().and_then(|c| *c.lock().expect("not poisoned"));
                let circle = match known {
                    Some(c) => c,
                    None => find_circle(&img, name, log)?,
                };
                if let Some(same) = &self.same_circle {
                    *same.lock().expect("not poisoned") = Some(circle);
                }
                mapping_for(setup::Circles::One(circle))?
            }
        };
        if job.estimates() {
            let found = job.estimate(&img, &mapping, (0.0, 1.0)).map_err(|e| match e {
                Error::Align(e) => anyhow::anyhow!("cannot align {name}: {e}"),
                Error::Exposure(e) => anyhow::anyhow!("cannot match the exposure of {name}: {e}"),
                other => other.into(),
            })?;
            if let Some(a) = &found.alignment {
                log.say(|| aligned(a));
                let searched = job.dual.as_ref().is_some_and(|(choice, _)| choice.turns_deg.is_none());
                if let Some(note) = a.turns_note().filter(|_| searched) {
                    say!("note: {name}: {note}");
                }
            }
            if let Some(e) = &found.exposure {
                log.say(|| matched(e));
            }
            mapping = found.apply(&mapping, |g| g);
        }
        log.say(|| mapping.describe());
        Ok(ReadPicture { img, metadata, mapping, output: output.to_owned(), format })
    }

    /// Corrects a picture read on the GPU.
    pub(crate) fn render(&self, remapper: &Remapper, p: ReadPicture) -> anyhow::Result<Corrected> {
        let out = still::correct(remapper, &p.img, &p.mapping, self.sampling)?;
        self.log.say(|| "corrected on the GPU".into());
        // Latlong outputs carry Photo Sphere XMP, so that panorama viewers open them as such
        // (not a VR180 frame's two eyes, which is not one panorama).
        let v = &p.mapping.view;
        let stereo = p.mapping.dual.as_ref().is_some_and(|b| b.eyes.is_some());
        let xmp = (v.projection == defish::model::Projection::Latlong && !stereo)
            .then(|| still::photo_sphere_xmp(v.width, v.height, v.hfov, v.vfov.unwrap_or(std::f64::consts::PI)));
        let encoding = still::Encoding { metadata: p.metadata, jpeg_quality: self.jpeg_quality, xmp };
        Ok(Corrected { img: out, encoding, output: p.output, format: p.format })
    }

    /// Writes a corrected picture (by way of a temporary file: all or nothing).
    pub(crate) fn write(&self, c: Corrected) -> anyhow::Result<()> {
        still::save_with(&c.img, &c.output, c.format, &c.encoding)?;
        self.log.say(|| format!("wrote {}", c.output.display()));
        Ok(())
    }
}

/// Corrects each of `inputs` into `folder`, reading, correcting and writing different files at
/// once; a file that fails gets its `error:` line and the others go on (exit status 1 at the
/// end). A progress bar on a terminal.
pub(crate) fn batch(job: &Correction, remapper: &Remapper, inputs: &[PathBuf], folder: &std::path::Path) -> anyhow::Result<()> {
    use std::io::IsTerminal;
    let jobs = defish::batch::jobs(inputs, folder);
    let bar = progress(Some(inputs.len() as u64), "files", std::io::stderr().is_terminal() && !job.log.on);
    let mut failed = 0usize;
    defish::batch::pipeline(
        &jobs,
        |j| {
            let j = j.as_ref().map_err(|e| anyhow::anyhow!("{e}"))?;
            let format = still::output_format(&j.output)?;
            job.read(&j.input, &j.output, format)
        },
        |_, read| job.render(remapper, read),
        |_, done| job.write(done),
        |i, result| {
            bar.inc(1);
            if let Err(e) = result {
                failed += 1;
                // Most messages name their file already; the others get its name in front.
                let (name, line) = (inputs[i].display().to_string(), error_line(&e));
                let line = if line.contains(&name) { line } else { format!("{name}: {line}") };
                bar.suspend(|| say!("error: {line}"));
            }
        },
    );
    bar.finish_and_clear();
    if failed > 0 {
        // The failed files' lines are printed; this one last.
        anyhow::bail!("{failed} of {} inputs failed", inputs.len());
    }
    Ok(())
}


/// The format an output is written in: `--format` for standard output (`-`), else the
/// extension's (and `--format`, if given, must agree with it).
pub(crate) fn output_format(path: &std::path::Path, given: Option<ImageFormatArg>) -> anyhow::Result<image::ImageFormat> {
    let given = given.map(ImageFormatArg::format);
    if decode::is_stdin(path) {
        return given.ok_or_else(|| usage("writing to standard output (-o -) needs --format png|jpg|tif"));
    }
    let format = still::output_format(path)?;
    if given.is_some_and(|g| g != format) {
        return Err(usage(&format!("--format does not match the extension of {}", path.display())));
    }
    Ok(format)
}

/// Two pictures of one size side by side, in the first one's pixel type.
pub(crate) fn side_by_side(a: &image::DynamicImage, b: &image::DynamicImage) -> image::DynamicImage {
    use image::DynamicImage as D;
    fn join<P: image::Pixel>(a: &image::ImageBuffer<P, Vec<P::Subpixel>>, b: &image::ImageBuffer<P, Vec<P::Subpixel>>) -> image::ImageBuffer<P, Vec<P::Subpixel>> {
        let mut out = image::ImageBuffer::new(a.width() + b.width(), a.height());
        image::imageops::replace(&mut out, a, 0, 0);
        image::imageops::replace(&mut out, b, i64::from(a.width()), 0);
        out
    }
    match a {
        D::ImageLuma8(x) => D::ImageLuma8(join(x, &b.to_luma8())),
        D::ImageLumaA8(x) => D::ImageLumaA8(join(x, &b.to_luma_alpha8())),
        D::ImageRgb8(x) => D::ImageRgb8(join(x, &b.to_rgb8())),
        D::ImageRgba8(x) => D::ImageRgba8(join(x, &b.to_rgba8())),
        D::ImageLuma16(x) => D::ImageLuma16(join(x, &b.to_luma16())),
        D::ImageLumaA16(x) => D::ImageLumaA16(join(x, &b.to_luma_alpha16())),
        D::ImageRgb16(x) => D::ImageRgb16(join(x, &b.to_rgb16())),
        _ => D::ImageRgba16(join(&a.to_rgba16(), &b.to_rgba16())),
    }
}

/// `job`'s mapping of a `width × height` picture with `circles`, its output checked against the
/// still limits and the output format.
fn checked_mapping(job: &setup::Job, circles: setup::Circles, (w, h): (u32, u32), pixel_bytes: u64, output: &std::path::Path, format: image::ImageFormat) -> anyhow::Result<Mapping> {
    let mapping = job.mapping(&job.view, circles, w, h)?;
    check_size("output", mapping.view.width, mapping.view.height, MAX_STILL_SIDE)?;
    still::check_fits(output, format, mapping.view.width, mapping.view.height, pixel_bytes, ".png")?;
    Ok(mapping)
}

/// Shard `i` of `n` of `inputs`: every `n`-th of the list sorted by path, from the `i`-th (the
/// same on every machine whatever order the shell listed them in).
pub(crate) fn shard(inputs: &[PathBuf], i: usize, n: usize) -> Vec<PathBuf> {
    let mut sorted = inputs.to_vec();
    sorted.sort();
    sorted.dedup();
    sorted.into_iter().skip(i).step_by(n).collect()
}

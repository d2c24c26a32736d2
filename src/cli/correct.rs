//! `defish correct`: stills, one or a folder at once.

use super::*;

pub(crate) fn correct(cli: &Cli, a: &CorrectArgs, log: &Log) -> anyhow::Result<()> {
    // Cheap checks first: the output's format, then the input's header against the device's
    // limit; decoding comes last.
    let folder = a.inputs.len() > 1 || a.output.is_dir();
    if !folder && a.same_circle {
        return Err(usage("--same-circle is for a batch: several inputs, or -o naming a folder"));
    }
    if folder && decode::is_stdin(&a.output) {
        return Err(usage("several inputs are written into a folder: -o FOLDER, not standard output"));
    }
    if folder && a.format.is_some() {
        return Err(usage("in a folder each output keeps its input's format; --format is for -o -"));
    }
    if a.inputs.len() > 1 && !a.output.is_dir() {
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
    if !folder {
        let input = &a.inputs[0];
        let read = job.read(input, &a.output, format.expect("one output file has a format"))?;
        let done = job.render(&remapper, read)?;
        return job.write(done);
    }
    batch(&job, &remapper, &a.inputs, &a.output)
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
        let mapping_for = |circles: setup::Circles| -> anyhow::Result<Mapping> {
            let mapping = job.mapping(&job.view, circles, w, h)?;
            check_size("output", mapping.view.width, mapping.view.height, MAX_STILL_SIDE)?;
            still::check_fits(output, format, mapping.view.width, mapping.view.height, pixel_bytes, ".png")?;
            Ok(mapping)
        };
        // With the circles given (or calibrated lenses) everything is checked before the
        // decode; detection needs the pixels.
        let given = if job.detects() { None } else { Some(mapping_for(job.given())?) };
        let (img, metadata) = encoded.decode_with_metadata()?;
        log.say(|| format!("read {} ({w}x{h}, {:?})", encoded.name, img.color()));
        let mut mapping = match given {
            Some(m) => m,
            None if job.dual.is_some() => {
                let (f, b) = find_circles(&img, &encoded.name, log)?;
                mapping_for(setup::Circles::Two(f, b))?
            }
            None => {
                let known = self.same_circle.as_ref().and_then(|c| *c.lock().expect("not poisoned"));
                let circle = match known {
                    Some(c) => c,
                    None => find_circle(&img, &encoded.name, log)?,
                };
                if let Some(same) = &self.same_circle {
                    *same.lock().expect("not poisoned") = Some(circle);
                }
                mapping_for(setup::Circles::One(circle))?
            }
        };
        if job.estimates() {
            let found = job.estimate(&img, &mapping, (0.0, 1.0)).map_err(|e| match e {
                setup::EstimateError::Align(e) => anyhow::anyhow!("cannot align {}: {e}", encoded.name),
                setup::EstimateError::Exposure(e) => anyhow::anyhow!("cannot match the exposure of {}: {e}", encoded.name),
            })?;
            if let Some(a) = &found.alignment {
                log.say(|| aligned(a));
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
        // Latlong outputs carry Photo Sphere XMP, so that panorama viewers open them as such.
        let v = &p.mapping.view;
        let xmp = (v.projection == defish::model::Projection::Latlong)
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
    let bar = if std::io::stderr().is_terminal() && !job.log.on {
        let bar = indicatif::ProgressBar::new(inputs.len() as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} files, {per_sec}, {eta} left")
                .expect("a valid template"),
        );
        bar
    } else {
        indicatif::ProgressBar::hidden()
    };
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

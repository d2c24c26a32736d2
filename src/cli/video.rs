//! `defish video IN... -o OUT`: a clip in one command. ffprobe reads the inputs, one ffmpeg
//! decodes them to YUV4MPEG2 at the source's depth, the stream machinery corrects the frames in
//! this process, and a second ffmpeg encodes them with the inputs' sound and subtitles copied,
//! into a temporary file renamed over the output when everything succeeded.

use std::cell::{Cell, OnceCell};
use std::io::IsTerminal;
use std::process::{Child, Command, Stdio};

use defish::spherical::Spherical;
use defish::stream::{self, Options};

use super::*;

/// What ffprobe says of an input's first video stream.
#[derive(Debug, Clone, PartialEq)]
struct Probe {
    width: u32,
    height: u32,
    /// `r_frame_rate`, as ffprobe writes it (`30000/1001`).
    rate: String,
    /// Bits a sample (8 or 10 and more).
    bits: u32,
    /// Frames, where the container says (MP4 and MOV do; without it the progress bar has no
    /// length).
    frames: Option<u64>,
    /// The [`COLOUR_TAGS`], where known.
    colour: [Option<String>; 4],
    /// Its video streams (what `-map 0:v:N` counts).
    video_tracks: usize,
}

/// The colour tags kept from input to output: ffprobe's name of each and ffmpeg's option
/// that sets it on the encoder.
const COLOUR_TAGS: [(&str, &str); 4] =
    [("color_primaries", "-color_primaries"), ("color_transfer", "-color_trc"), ("color_space", "-colorspace"), ("color_range", "-color_range")];

/// `tool` on PATH (looked up there, not run: starting ffmpeg costs a tenth of a second), or
/// an error saying what to install.
fn tool(name: &str) -> anyhow::Result<&str> {
    let on_path = std::env::var_os("PATH").is_some_and(|path| std::env::split_paths(&path).any(|dir| runnable(&dir.join(name))));
    if !on_path {
        anyhow::bail!("`defish video` runs {name}, which is not on PATH: install ffmpeg (it brings ffprobe), for example `apt-get install ffmpeg`");
    }
    Ok(name)
}

/// Whether `path` is a file that may be run.
fn runnable(path: &std::path::Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        path.metadata().is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
    }
    #[cfg(not(unix))]
    {
        path.is_file() || path.with_extension("exe").is_file()
    }
}

fn probe(ffprobe: &str, input: &std::path::Path) -> anyhow::Result<Probe> {
    let out = Command::new(ffprobe)
        .args(["-v", "error", "-select_streams", "v", "-show_entries"])
        .arg(COLOUR_TAGS.iter().fold("stream=width,height,r_frame_rate,pix_fmt,bits_per_raw_sample,nb_frames".to_owned(), |list, (tag, _)| list + "," + tag))
        .args(["-of", "json"])
        .arg(input)
        .output()?;
    if !out.status.success() {
        anyhow::bail!("ffprobe cannot read {}: {}", input.display(), String::from_utf8_lossy(&out.stderr).trim());
    }
    let v: serde_json::Value = serde_json::from_slice(&out.stdout)?;
    let s = &v["streams"][0];
    let num = |k: &str| s[k].as_u64().or_else(|| s[k].as_str().and_then(|t| t.parse().ok()));
    let (Some(width), Some(height)) = (num("width"), num("height")) else {
        anyhow::bail!("{} has no video stream", input.display());
    };
    let pix_fmt = s["pix_fmt"].as_str().unwrap_or("");
    let deep = pix_fmt.contains("10") || pix_fmt.contains("12") || pix_fmt.contains("16");
    let bits = num("bits_per_raw_sample").map_or(if deep { 10 } else { 8 }, |b| b as u32).max(if deep { 10 } else { 8 });
    let text = |k: &str| s[k].as_str().filter(|t| !t.is_empty() && *t != "unknown").map(str::to_owned);
    Ok(Probe {
        width: width as u32,
        height: height as u32,
        rate: s["r_frame_rate"].as_str().unwrap_or("0/0").to_owned(),
        bits,
        frames: num("nb_frames"),
        colour: COLOUR_TAGS.map(|(tag, _)| text(tag)),
        video_tracks: v["streams"].as_array().map_or(0, Vec::len),
    })
}

/// The inputs as ffmpeg takes them: one file, or several joined in order by the concat
/// demuxer (a list in `dir`).
fn input_args(inputs: &[PathBuf], dir: &std::path::Path) -> anyhow::Result<Vec<std::ffi::OsString>> {
    if let [one] = inputs {
        return Ok(vec!["-i".into(), one.into()]);
    }
    let list = dir.join("inputs.txt");
    let mut text = String::new();
    for p in inputs {
        let abs = std::fs::canonicalize(p).map_err(|e| anyhow::anyhow!("cannot open input {}: {e}", p.display()))?;
        text.push_str(&format!("file '{}'\n", abs.display().to_string().replace('\'', "'\\''")));
    }
    std::fs::write(&list, text)?;
    Ok(vec!["-f".into(), "concat".into(), "-safe".into(), "0".into(), "-i".into(), list.into()])
}

/// Ends the children that are still running.
fn end(children: &mut [&mut Child]) {
    for c in children {
        let _ = c.kill();
        let _ = c.wait();
    }
}

pub(crate) fn video(cli: &Cli, a: &VideoArgs, log: &Log) -> anyhow::Result<()> {
    let folder = a.output.is_dir();
    if a.shard.is_some() && !folder {
        return Err(usage("--shard shares a batch's clips: -o naming a folder, each input its own clip there"));
    }
    if !folder {
        check_container(&a.output)?;
    }
    let tools = (tool("ffmpeg")?, tool("ffprobe")?);
    // The GPU opens on its own thread while ffprobe reads the first input, once for a batch.
    std::thread::scope(|s| {
        let gpu = Gpu { opening: Cell::new(Some(s.spawn(|| open_gpu(cli, log)))), opened: OnceCell::new() };
        clips(a, folder, tools, &gpu, log)
    })
}

/// Fails before any work unless `output` can be a new clip: a file (not a folder that does not
/// exist yet) in a folder that exists, with an extension that names its container, as ffmpeg
/// picks the container by it.
fn check_container(output: &std::path::Path) -> anyhow::Result<()> {
    if output.as_os_str().to_string_lossy().ends_with(std::path::MAIN_SEPARATOR) {
        return Err(usage(&format!("-o {} names a folder, and there is none (make it first)", output.display())));
    }
    check_writable(output)?;
    if output.extension().is_none_or(|e| e.is_empty()) {
        return Err(usage(&format!("-o {} has no extension, and ffmpeg picks the container by it: name it .mp4, .mov, .mkv or another that ffmpeg writes", output.display())));
    }
    Ok(())
}

/// The GPU that a thread opens, waited for where the first clip needs it.
struct Gpu<'scope> {
    opening: Cell<Option<std::thread::ScopedJoinHandle<'scope, anyhow::Result<Remapper>>>>,
    opened: OnceCell<Result<Remapper, String>>,
}

impl Gpu<'_> {
    fn get(&self) -> anyhow::Result<&Remapper> {
        let opened = self.opened.get_or_init(|| {
            let opening = self.opening.take().expect("the GPU thread is joined once");
            opening.join().expect("the GPU thread panicked").map_err(|e| format!("{e:#}"))
        });
        opened.as_ref().map_err(|e| anyhow::anyhow!("{e}"))
    }
}

/// The clip of `a`'s inputs, or each input's own clip in the folder `a.output`.
fn clips(a: &VideoArgs, folder: bool, tools: (&str, &str), gpu: &Gpu<'_>, log: &Log) -> anyhow::Result<()> {
    if !folder {
        return clip(a, &a.inputs, &a.output, tools, gpu, log);
    }
    // A batch: each input its own clip in the folder, under its own name.
    let mine = match a.shard {
        Some((i, n)) => {
            let mine = shard(&a.inputs, i, n);
            log.say(|| format!("shard {i}/{n}: {} of {} inputs", mine.len(), a.inputs.len()));
            mine
        }
        None => a.inputs.clone(),
    };
    let mut failed = 0usize;
    for input in &mine {
        let Some(name) = input.file_name() else {
            failed += 1;
            say!("error: {} names no file", input.display());
            continue;
        };
        if let Err(e) = clip(a, std::slice::from_ref(input), &a.output.join(name), tools, gpu, log) {
            failed += 1;
            let (name, line) = (input.display().to_string(), error_line(&e));
            say!("error: {}", if line.contains(&name) { line } else { format!("{name}: {line}") });
        }
    }
    if failed > 0 {
        anyhow::bail!("{failed} of {} inputs failed", mine.len());
    }
    Ok(())
}

/// One output clip of `inputs` (joined in order, or a pair's two files).
fn clip(a: &VideoArgs, inputs: &[PathBuf], output: &std::path::Path, (ffmpeg, ffprobe): (&str, &str), gpu: &Gpu<'_>, log: &Log) -> anyhow::Result<()> {
    for input in inputs {
        if std::fs::canonicalize(input).ok().is_some_and(|p| std::fs::canonicalize(output).ok() == Some(p)) {
            return Err(usage(&format!("-o {} is an input: the output is written beside it, never over it", output.display())));
        }
    }
    let probes: Vec<Probe> = inputs.iter().map(|p| probe(ffprobe, p)).collect::<anyhow::Result<_>>()?;
    let first = &probes[0];
    for (p, path) in probes.iter().zip(inputs).skip(1) {
        if (p.width, p.height, &p.rate) != (first.width, first.height, &first.rate) {
            anyhow::bail!(
                "the inputs are joined in order, so they are one size and rate: {} is {}x{} at {}, {} is {}x{} at {}",
                inputs[0].display(),
                first.width,
                first.height,
                first.rate,
                path.display(),
                p.width,
                p.height,
                p.rate
            );
        }
    }
    // A pair of lenses side by side: a dual pair (back to back) or a stereo pair (VR180).
    let two = a.dual.dual || a.dual.stereo;
    if a.tracks.is_some() && (!two || inputs.len() != 1) {
        return Err(usage("--tracks A,B takes a pair's two video tracks of one input file: with --dual or --stereo and one input"));
    }
    if let Some(tracks) = a.tracks.filter(|t| t.iter().any(|&t| t as usize >= first.video_tracks)) {
        let n = first.video_tracks;
        return Err(usage(&format!(
            "--tracks {},{}: {} has {n} video track{} (counted from 0), and a pair's two lenses are two of them",
            tracks[0],
            tracks[1],
            inputs[0].display(),
            if n == 1 { "" } else { "s" }
        )));
    }
    let deep = first.bits > 8;
    // Chapters add up; a pair's two files are the same frames.
    let pair_files = two && inputs.len() == 2;
    let frames: Option<u64> = if pair_files { first.frames } else { probes.iter().map(|p| p.frames).sum() };
    log.say(|| format!("{} input{}: {}x{} at {} fps, {} bits, {} frames", inputs.len(), if inputs.len() == 1 { "" } else { "s" }, first.width, first.height, first.rate, first.bits, frames.map_or("?".into(), |f| f.to_string())));

    if let Some((w, h)) = a.size.filter(|(w, h)| w % 2 != 0 || h % 2 != 0) {
        return Err(usage(&format!("--size {w}x{h}: the video's 4:2:0 encoding takes even sides")));
    }
    let (lens, view, sampling, dual) = a.dual.with(&a.chain, &a.sampling, a.size)?;
    say_lens(log, &lens);
    // A dual pair from two files (`--dual FRONT BACK`) or two tracks (`--tracks A,B`), side by
    // side: given circles are each picture's own, the back one moves right by the front's width.
    let pair = two && (inputs.len() == 2 || a.tracks.is_some());
    let mut dual = dual;
    if let (true, Some((_, setup::DualLenses::Ideal(Some((_, back)))))) = (pair, &mut dual) {
        back.cx += f64::from(first.width);
    }
    // The encoders take 4:2:0 at even sides: a default size is made even.
    let opts = Options { job: setup::Job { lens, view, circle: a.chain.circle, dual }, interp: sampling, view_path: None, even: true };

    // The output: a temporary file beside it, renamed when the encoder has finished.
    let out_dir = match output.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
        _ => PathBuf::from("."),
    };
    let ext = output.extension().map(|e| e.to_string_lossy().to_lowercase()).unwrap_or_default();
    // A new file's permissions (0666 less the umask), not a temporary file's 0600.
    let suffix = format!(".{ext}");
    let mut temp = tempfile::Builder::new();
    temp.prefix(".defish-video-").suffix(&suffix);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        temp.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let temp = temp.tempfile_in(&out_dir)
        .map_err(|e| anyhow::anyhow!("cannot write beside {}: {e}", output.display()))?;
    defish::interrupt::critical().register(temp.path());
    let work = tempfile::tempdir()?;
    let inputs_joined = inputs.len() > 1 && !pair;
    let inputs = if pair && a.tracks.is_none() {
        vec!["-i".into(), inputs[0].clone().into(), "-i".into(), inputs[1].clone().into()]
    } else {
        input_args(inputs, work.path())?
    };

    let mut decode = Command::new(ffmpeg);
    decode.args(["-v", "error", "-nostdin"]).args(&inputs);
    let video = match (pair, a.tracks) {
        (true, Some([t0, t1])) => Some(format!("[0:v:{t0}][0:v:{t1}]hstack=inputs=2[v]")),
        (true, None) => Some("[0:v:0][1:v:0]hstack=inputs=2[v]".to_owned()),
        _ => None,
    };
    match &video {
        Some(graph) => decode.args(["-filter_complex", graph.as_str(), "-map", "[v]"]),
        None => decode.args(["-map", "0:v:0"]),
    };
    // Joined inputs: the concat demuxer starts the whole at its earliest packet (an AAC
    // encoder's priming, 20-odd ms before the first frame), and the constant-rate output would
    // fill that with a copy of the first frame; the joined video starts at its first frame, so
    // that each input frame is written once.
    if video.is_none() && inputs_joined {
        decode.args(["-vf", "setpts=PTS-STARTPTS"]);
    }
    decode.args(["-f", "yuv4mpegpipe", "-strict", "-1", "-pix_fmt", if deep { "yuv420p10le" } else { "yuv420p" }, "-"]);
    let encoder = a.encoder.clone().unwrap_or_else(|| if deep { "libx265".into() } else { "libx264".into() });
    let mut encode = Command::new(ffmpeg);
    encode.args(["-v", "error", "-nostdin", "-y", "-f", "yuv4mpegpipe", "-i", "-"]).args(&inputs[..if pair && a.tracks.is_none() { 2 } else { inputs.len() }]);
    // The video from defish; sound and subtitles (mov_text in MP4 and MOV) and the container's
    // metadata (creation time) from the inputs.
    encode.args(["-map", "0:v:0", "-map", "1:a?", "-map", "1:s?", "-map_metadata", "1", "-c:a", "copy"]);
    encode.args(["-c:s", if matches!(ext.as_str(), "mp4" | "mov" | "m4v") { "mov_text" } else { "copy" }]);
    encode.args(["-c:v", &encoder, "-crf", &a.crf.to_string(), "-pix_fmt", if deep { "yuv420p10le" } else { "yuv420p" }]);
    for ((_, flag), value) in COLOUR_TAGS.iter().zip(&first.colour) {
        if let Some(v) = value {
            encode.args([flag, v.as_str()]);
        }
    }
    if let Some(extra) = &a.encoder_args {
        encode.args(extra.split_whitespace());
    }
    encode.arg(temp.path());
    log.say(|| format!("decoder: {decode:?}"));
    log.say(|| format!("encoder: {encode:?}"));
    let mut dec = decode.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn()?;
    let mut enc = match encode.stdin(Stdio::piped()).stderr(Stdio::piped()).spawn() {
        Ok(c) => c,
        Err(e) => {
            end(&mut [&mut dec]);
            return Err(e.into());
        }
    };
    let remapper = match gpu.get() {
        Ok(r) => r,
        Err(e) => {
            end(&mut [&mut dec, &mut enc]);
            defish::interrupt::critical().forget(temp.path());
            return Err(e);
        }
    };
    let (Some(reader), Some(writer)) = (dec.stdout.take(), enc.stdin.take()) else { unreachable!("both piped") };
    let bar = progress(frames, "frames", std::io::stderr().is_terminal());
    let result = stream::run(remapper, stream::Input::Y4m, &opts, reader, writer, |done, _| bar.set_position(done));
    bar.finish_and_clear();
    // ffmpeg's words name the output by the temporary file's name: the user's name instead.
    let named = |said: &str| said.trim().replace(&temp.path().display().to_string(), &output.display().to_string());
    let stderr_of = |c: &mut Child| {
        let mut s = String::new();
        if let Some(mut e) = c.stderr.take() {
            let _ = std::io::Read::read_to_string(&mut e, &mut s);
        }
        s
    };
    let report = match result {
        Ok(r) => {
            for remark in &r.remarks {
                say!("note: {remark}");
            }
            r
        }
        Err(e) => {
            let (d, n) = (stderr_of(&mut dec), named(&stderr_of(&mut enc)));
            end(&mut [&mut dec, &mut enc]);
            defish::interrupt::critical().forget(temp.path());
            use defish::Error as E;
            match e {
                // An encoder that stopped closed defish's output, and the decoder then its own:
                // the encoder's words are the reason.
                E::Closed if !n.is_empty() => anyhow::bail!("ffmpeg's encoder stopped: {n}"),
                // A decoder that stopped left defish an empty or cut stream: its words are.
                E::StreamHeader(_) | E::StreamRead(_) | E::FrameCut { .. } if !d.trim().is_empty() => anyhow::bail!("ffmpeg's decoder stopped: {}", d.trim()),
                E::Closed | E::StreamHeader(_) | E::StreamRead(_) | E::StreamWrite(_) | E::FrameCut { .. } => anyhow::bail!(
                    "{e}{}{}",
                    if d.trim().is_empty() { String::new() } else { format!("; the decoder said: {}", d.trim()) },
                    if n.is_empty() { String::new() } else { format!("; the encoder said: {n}") }
                ),
                // defish's own reason (no circle on the first frame, a view it cannot make)
                // stopped both, whose words are then only the broken pipes it left.
                _ => anyhow::bail!("{e}"),
            }
        }
    };
    let dec_ok = dec.wait()?.success();
    let enc_status = enc.wait()?;
    if !dec_ok || !enc_status.success() {
        let (d, n) = (stderr_of(&mut dec), named(&stderr_of(&mut enc)));
        defish::interrupt::critical().forget(temp.path());
        if dec_ok {
            anyhow::bail!("ffmpeg's encoder stopped: {n}");
        }
        anyhow::bail!("ffmpeg's decoder stopped: {}{}", d.trim(), if n.is_empty() { String::new() } else { format!("; the encoder said: {n}") });
    }
    // A latlong of the whole sphere, a VR180 frame or a cubemap in V2's layout is marked as
    // players look for it.
    let view = &opts.job.view;
    let stereo = opts.job.dual.as_ref().is_some_and(|(c, _)| c.stereo.is_some());
    let sphere = view.projection == defish::model::Projection::Latlong
        && (view.hfov_deg == Some(360.0) || (view.hfov_deg.is_none() && opts.job.dual.is_some()))
        && view.vfov_deg.is_none_or(|v| v == 180.0);
    let what = match view.projection {
        _ if stereo => Some(Spherical::Vr180),
        defish::model::Projection::CubemapSv3d => Some(Spherical::Cubemap),
        defish::model::Projection::Eac => Some(Spherical::Eac(report.out_size.0, report.out_size.1)),
        defish::model::Projection::Cubemap | defish::model::Projection::Cubemap6x1 | defish::model::Projection::Cubemap1x6 => {
            say!("warning: the 360° metadata players read has no form for this layout (Spherical Video V2 knows one cubemap, --cube-layout 3x2-sv3d), so {} is not marked as a spherical video", output.display());
            None
        }
        _ => sphere.then_some(Spherical::Sphere),
    };
    if let Some(what) = what {
        let said = match what {
            Spherical::Vr180 => "a VR180 video (Spherical Video V2, stereo left-right)",
            Spherical::Cubemap => "a 360° cubemap video (Spherical Video V2)",
            Spherical::Eac(..) => "a 360° equi-angular cubemap video (Spherical Video V2's mesh projection)",
            Spherical::Sphere => "a 360° equirectangular video (Spherical Video V1 and V2)",
        };
        match ext.as_str() {
            "mp4" | "mov" | "m4v" => match defish::spherical::mark(temp.path(), what) {
                Ok(()) => log.say(|| format!("marked as {said}")),
                Err(e) => say!("warning: {e}"),
            },
            _ => say!("warning: {} is not MP4 or MOV: the metadata of {said} is not written", output.display()),
        }
    }
    {
        let mut c = defish::interrupt::critical();
        let path = temp.path().to_owned();
        temp.persist(output).map_err(|e| anyhow::anyhow!("cannot write {}: {}", output.display(), e.error))?;
        c.forget(&path);
    }
    log.say(|| format!("wrote {}: {} frames {}x{} -> {}x{} in {:.2} s ({:.1} frames/s)", output.display(), report.frames, report.in_size.0, report.in_size.1, report.out_size.0, report.out_size.1, report.seconds, report.frames as f64 / report.seconds.max(1e-9)));
    Ok(())
}

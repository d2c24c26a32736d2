//! The benchmark harness behind `defish bench`: generated fisheye frames at several sizes,
//! corrected as stills (set-up included) and as streams (set-up excluded), timed per stage,
//! and optionally measured side by side with ffmpeg's `v360` filter on the same frames.

use std::io::Write;
use std::process::{Command, Stdio};
use std::time::Instant;

use image::DynamicImage;
use serde_json::json;

use crate::model::{Circle, Mapping};
use crate::gpu::{PlaneFormat, PlaneSpec, Remapper, Route, Routing};
use crate::{Error, Interp, Sampling};

/// One measured case.
#[derive(Debug, Clone)]
pub struct Case {
    /// What was measured: `still`, `stream`, `y4m`, `still-16bit`, `detect`, `ffmpeg-v360` (and
    /// the other rows of `run`).
    pub name: String,
    /// Frame width and height (output = input for the remap cases).
    pub width: u32,
    /// Frame height.
    pub height: u32,
    /// Milliseconds a frame: median, min and max of the repeats.
    pub ms: [f64; 3],
    /// Host-timed stages of one frame, each waited for in turn: upload, compute, readback (ms).
    pub stages: Option<[f64; 3]>,
    /// The GPU's time for the same stages' commands, from timestamps (ms), where the adapter
    /// has them.
    pub gpu_stages: Option<[f64; 3]>,
    /// The route the planes took.
    pub route: Option<Route>,
    /// ffmpeg's milliseconds a frame over defish's, where compared.
    pub ratio: Option<f64>,
}

impl Case {
    /// The stage times the table shows: the GPU's where there are timestamps, else the host's.
    pub fn shown_stages(&self) -> Option<[f64; 3]> {
        self.gpu_stages.or(self.stages)
    }

    /// Output megapixels a second at the median time.
    pub fn mpix_per_s(&self) -> f64 {
        f64::from(self.width) * f64::from(self.height) / 1e6 / (self.ms[0] / 1e3)
    }

    /// The case as a JSON object.
    pub fn to_json(&self, adapter: &str) -> serde_json::Value {
        json!({
            "name": self.name,
            "adapter": adapter,
            "width": self.width,
            "height": self.height,
            "ms_per_frame": self.ms[0],
            "min_ms": self.ms[1],
            "max_ms": self.ms[2],
            "mpix_per_s": self.mpix_per_s(),
            "upload_ms": self.shown_stages().map(|s| s[0]),
            "compute_ms": self.shown_stages().map(|s| s[1]),
            "readback_ms": self.shown_stages().map(|s| s[2]),
            "stage_clock": self.stages.map(|_| if self.gpu_stages.is_some() { "gpu timestamps" } else { "host timers" }),
            "host_upload_ms": self.stages.map(|s| s[0]),
            "host_compute_ms": self.stages.map(|s| s[1]),
            "host_readback_ms": self.stages.map(|s| s[2]),
            "route": self.route.map(|r| format!("{r:?}")),
            "ffmpeg_ratio": self.ratio,
        })
    }
}

/// What to run.
#[derive(Debug, Clone)]
pub struct Settings {
    /// Square frame sides.
    pub sizes: Vec<u32>,
    /// Run ffmpeg's v360 on the same frames where ffmpeg is on PATH.
    pub compare: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Self { sizes: vec![1024, 2048, 4096, 8192], compare: false }
    }
}

fn median_min_max(mut v: Vec<f64>) -> [f64; 3] {
    v.sort_by(f64::total_cmp);
    [v[v.len() / 2], v[0], v[v.len() - 1]]
}

/// Repeats for a frame of `side` px: fewer for the large ones, to keep the run short.
fn repeats(side: u32) -> usize {
    match side {
        0..=1024 => 9,
        1025..=2048 => 7,
        2049..=4096 => 5,
        _ => 3,
    }
}

/// A fisheye-like test frame: a textured disc inscribed in a black square (RGBA). Content
/// does not change the work; a disc keeps the fill and the rim realistic.
pub fn frame(side: u32) -> Vec<u8> {
    let c = f64::from(side) / 2.0;
    let mut v = vec![0u8; side as usize * side as usize * 4];
    for (k, px) in v.chunks_exact_mut(4).enumerate() {
        let (x, y) = ((k as u32 % side) as f64 + 0.5, (k as u32 / side) as f64 + 0.5);
        if (x - c).hypot(y - c) <= c {
            let (i, j) = (x as u32, y as u32);
            px.copy_from_slice(&[((i * 7) ^ (j * 3)) as u8, (j * 5) as u8, ((i + j) * 2) as u8, 255]);
        } else {
            px[3] = 255;
        }
    }
    v
}

/// The planes of a 4:2:0 frame made from an RGBA [`frame`]: luma from its green channel,
/// chroma from red and blue at every other pixel of every other row; 8-bit, or 10-bit as two
/// little-endian bytes a sample (`deep`).
fn yuv_frame(rgba: &[u8], side: u32, deep: bool) -> Vec<Vec<u8>> {
    let s = side as usize;
    let c = s.div_ceil(2);
    let at = |x: usize, y: usize, ch: usize| rgba[(y * s + x) * 4 + ch];
    let luma: Vec<u8> = (0..s * s).map(|k| at(k % s, k / s, 1)).collect();
    let chroma = |ch| -> Vec<u8> { (0..c * c).map(|k| at(2 * (k % c), 2 * (k / c), ch)).collect() };
    let planes = [luma, chroma(0), chroma(2)];
    if !deep {
        return planes.to_vec();
    }
    planes.iter().map(|p| p.iter().flat_map(|&v| (u16::from(v) << 2).to_le_bytes()).collect()).collect()
}

fn mapping(side: u32) -> Mapping {
    let c = f64::from(side) / 2.0;
    Mapping::new(Circle::new(c, c, c), 180.0, Some((side, side))).expect("valid")
}

/// The same lens through a perspective view 100° across, turned 20° right and 10° up (the
/// `perspective` rows: the view most users want).
fn perspective(side: u32) -> Mapping {
    let mut m = mapping(side);
    m.view.projection = crate::model::Projection::Perspective;
    m.view.hfov = 100f64.to_radians();
    m.view.rotation = crate::model::rotation(20f64.to_radians(), 10f64.to_radians(), 0.0);
    m
}

/// Runs every case and returns them in order; `progress` hears about each as it finishes.
pub fn run(remapper: &Remapper, settings: &Settings, mut progress: impl FnMut(&Case)) -> Result<Vec<Case>, Error> {
    let mut cases = Vec::new();
    let mut push = |c: Case, cases: &mut Vec<Case>| {
        progress(&c);
        cases.push(c);
    };
    let ffmpeg = settings.compare && has_ffmpeg();
    for &side in &settings.sizes {
        let m = mapping(side);
        let input = frame(side);
        let spec = PlaneSpec::full(PlaneFormat::Rgba8, side, side, &m);
        let n = repeats(side);

        // Still: plan (textures or buffers made, parameters uploaded) and one frame.
        push(still_case(remapper, &m, spec, &input, "still")?, &mut cases);

        // Stream: one plan, then frames; at 2048² each route as well, for the notes.
        if side == 2048 {
            for route in [Route::Texture, Route::Buffer] {
                let mut c = stream_case(remapper, &m, spec, &input, n, Routing::Force(route))?;
                c.name = format!("stream-{}", format!("{route:?}").to_lowercase());
                push(c, &mut cases);
            }
        }
        let mut stream = stream_case(remapper, &m, spec, &input, n, Routing::Stream)?;
        let ff = if ffmpeg { ffmpeg_v360(side, "rgba", &input) } else { None };
        stream.ratio = ff.map(|f| f[0] / stream.ms[0]);
        push(stream, &mut cases);
        // The wide kernels (geometry.md §10) on the same frames, at the sizes the notes compare.
        if side == 2048 || side == 4096 {
            for interp in [Interp::Bicubic, Interp::Lanczos3] {
                let mut c = stream_case_with(remapper, &m, spec, &input, n, Routing::Stream, interp)?;
                c.name = format!("{interp:?}").to_lowercase();
                push(c, &mut cases);
            }
        }
        // Antialiasing where the output is 4x smaller than the source (geometry.md §10): plain and
        // antialiased bilinear on the same frames.
        if side == 4096 {
            let small = Mapping::new(Circle::new(2048.0, 2048.0, 2048.0), 180.0, Some((1024, 1024))).expect("valid");
            let spec = PlaneSpec::full(PlaneFormat::Rgba8, side, side, &small);
            for (name, sampling) in [("to-1024", Sampling::from(Interp::Bilinear)), ("antialias-1024", Sampling { interp: Interp::Bilinear, antialias: true })] {
                let mut c = stream_case_with(remapper, &small, spec, &input, n, Routing::Stream, sampling)?;
                c.name = name.into();
                push(c, &mut cases);
            }
        }
        let mut persp = stream_case(remapper, &perspective(side), spec, &input, n, Routing::Stream)?;
        persp.name = "perspective".into();
        push(persp, &mut cases);
        // A dual-fisheye frame of the same size (geometry.md §11): two 190° circles side by side
        // into the whole sphere, side x side/2.
        if side == 2048 || side == 4096 {
            let q = f64::from(side) / 4.0;
            let lens = crate::setup::LensChoice::Ideal { kind: crate::model::Ideal::Equidistant, fov_deg: 190.0 };
            let view = crate::setup::ViewChoice { size: Some((side, side / 2)), ..Default::default() };
            let circles = (Circle::new(q, 2.0 * q, q), Circle::new(3.0 * q, 2.0 * q, q));
            let dual = crate::setup::dual_mapping((&lens, &lens), &view, &Default::default(), Some(circles), side, side)?;
            let spec = PlaneSpec::full(PlaneFormat::Rgba8, side, side, &dual);
            let mut c = stream_case(remapper, &dual, spec, &input, n, Routing::Stream)?;
            c.name = "dual".into();
            if ffmpeg {
                c.ratio = ffmpeg_filter(side, "rgba", &input, &v360_dual_filter(side)).map(|f| f[0] / c.ms[0]);
            }
            push(c, &mut cases);
        }
        // YUV4MPEG2 streams: the GPU planes `stream --format y4m` makes of 4:2:0 frames,
        // 8-bit and 10-bit, with ffmpeg's v360 on the same planes (up to 2048²).
        if side <= 2048 {
            for (name, tag, pix_fmt) in [("y4m", "420jpeg", "yuv420p"), ("y4m-10bit", "420p10", "yuv420p10le")] {
                let gpu_planes = crate::stream::Y4mPlanes::new(remapper, tag, (side, side), &m).map_err(|e| Error::Unsupported(e.to_string()))?;
                let planes = yuv_frame(&input, side, tag == "420p10");
                // As the stream's upload packs them (the packing itself is not timed).
                let packed = gpu_planes.inputs(&planes.iter().map(Vec::as_slice).collect::<Vec<_>>());
                let inputs: Vec<&[u8]> = packed.iter().map(Vec::as_slice).collect();
                let mut c = planes_case(remapper, &m, &gpu_planes.specs, &inputs, n, Routing::Stream, Interp::Bilinear)?;
                c.name = name.into();
                if ffmpeg {
                    c.ratio = ffmpeg_v360(side, pix_fmt, &planes.concat()).map(|f| f[0] / c.ms[0]);
                }
                push(c, &mut cases);
            }
        }
        if let Some(ms) = ff {
            let c = Case {
                name: "ffmpeg-v360".into(),
                width: side,
                height: side,
                ms,
                stages: None,
                gpu_stages: None,
                route: None,
                ratio: None,
            };
            push(c, &mut cases);
        }
        if side == 2048 {
            let input16: Vec<u16> = input.iter().map(|&v| u16::from(v) * 257 + 3).collect();
            let spec16 = PlaneSpec::full(PlaneFormat::Rgba16, side, side, &m);
            push(still_case(remapper, &m, spec16, bytemuck::cast_slice(&input16), "still-16bit")?, &mut cases);
        }
    }

    // Circle detection of a 4000 × 4000 picture.
    let side = 4000;
    let img = DynamicImage::ImageRgba8(image::RgbaImage::from_raw(side, side, frame(side)).expect("size"));
    let mut times = Vec::new();
    for _ in 0..repeats(4096) {
        let t = Instant::now();
        let d = crate::detect::detect(&img).map_err(|e| Error::Unsupported(format!("benchmark frame: {e}")))?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
        std::hint::black_box(d);
    }
    push(
        Case {
            name: "detect".into(),
            width: side,
            height: side,
            ms: median_min_max(times),
            stages: None,
            gpu_stages: None,
            route: None,
            ratio: None,
        },
        &mut cases,
    );
    Ok(cases)
}

/// `n` frames of one plan, after a warm-up frame.
fn stream_case(
    remapper: &Remapper,
    m: &Mapping,
    spec: PlaneSpec,
    input: &[u8],
    n: usize,
    routing: Routing,
) -> Result<Case, Error> {
    stream_case_with(remapper, m, spec, input, n, routing, Interp::Bilinear)
}

/// [`stream_case`] with the sampler `interp`.
fn stream_case_with(
    remapper: &Remapper,
    m: &Mapping,
    spec: PlaneSpec,
    input: &[u8],
    n: usize,
    routing: Routing,
    interp: impl Into<Sampling>,
) -> Result<Case, Error> {
    planes_case(remapper, m, &[spec], &[input], n, routing, interp)
}

/// [`stream_case_with`] for a frame of several planes (`inputs`, one a plane of `specs`).
fn planes_case(
    remapper: &Remapper,
    m: &Mapping,
    specs: &[PlaneSpec],
    inputs: &[&[u8]],
    n: usize,
    routing: Routing,
    interp: impl Into<Sampling>,
) -> Result<Case, Error> {
    let mut outs: Vec<Vec<u8>> = specs.iter().map(|s| vec![0u8; s.output_len()]).collect();
    let plan = remapper.plan(m, interp, specs, routing)?;
    let run = |outs: &mut [Vec<u8>]| remapper.run(&plan, inputs, &mut slices(outs));
    run(&mut outs)?;
    let mut times = Vec::new();
    for _ in 0..n {
        let t = Instant::now();
        run(&mut outs)?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    remap_case(remapper, "stream", &plan, inputs, &mut outs, times)
}

/// Each plane's output buffer, as `Remapper::run` takes them.
fn slices(outs: &mut [Vec<u8>]) -> Vec<&mut [u8]> {
    outs.iter_mut().map(Vec::as_mut_slice).collect()
}

/// A remap case from its frame times (ms), with the stage times of `n` more frames on `plan`.
fn remap_case(
    remapper: &Remapper,
    name: &str,
    plan: &crate::gpu::Plan,
    inputs: &[&[u8]],
    outs: &mut [Vec<u8>],
    times: Vec<f64>,
) -> Result<Case, Error> {
    let (host, gpu) = stage_medians(remapper, plan, inputs, outs, times.len())?;
    let spec = plan.planes().next().expect("a plane");
    Ok(Case {
        name: name.into(),
        width: spec.out_width,
        height: spec.out_height,
        ms: median_min_max(times),
        stages: Some(host),
        gpu_stages: gpu,
        route: plan.routes().next(),
        ratio: None,
    })
}

/// Each stage's median over `n` frames, each stage waited for in turn (ms): on the host's clock
/// and, where there are timestamps, on the GPU's.
fn stage_medians(
    remapper: &Remapper,
    plan: &crate::gpu::Plan,
    inputs: &[&[u8]],
    outs: &mut [Vec<u8>],
    n: usize,
) -> Result<([f64; 3], Option<[f64; 3]>), Error> {
    let mut runs = Vec::new();
    for _ in 0..n {
        runs.push(remapper.run_timed(plan, inputs, &mut slices(outs))?);
    }
    let medians = |v: Vec<[f64; 3]>| [0, 1, 2].map(|k| median_min_max(v.iter().map(|r| r[k] * 1e3).collect())[0]);
    let host = medians(runs.iter().map(|r| r.host).collect());
    let gpu = runs.iter().map(|r| r.gpu).collect::<Option<Vec<_>>>().map(medians);
    Ok((host, gpu))
}

/// A still: making the plan and one frame, repeated.
fn still_case(remapper: &Remapper, m: &Mapping, spec: PlaneSpec, input: &[u8], name: &str) -> Result<Case, Error> {
    let mut outs = vec![vec![0u8; spec.output_len()]];
    let n = repeats(spec.width);
    let mut times = Vec::new();
    for _ in 0..n {
        let t = Instant::now();
        let plan = remapper.plan(m, Interp::Bilinear, &[spec], Routing::Still)?;
        remapper.run(&plan, &[input], &mut [&mut outs[0]])?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let plan = remapper.plan(m, Interp::Bilinear, &[spec], Routing::Still)?;
    remap_case(remapper, name, &plan, &[input], &mut outs, times)
}

/// Whether `ffmpeg` runs.
pub fn has_ffmpeg() -> bool {
    Command::new("ffmpeg").arg("-version").stdout(Stdio::null()).stderr(Stdio::null()).status().is_ok_and(|s| s.success())
}

/// The v360 filter equivalent to defish's mapping of a centred inscribed circle: fisheye in,
/// equirect out, 180° both ways, bilinear.
pub fn v360_filter(side: u32) -> String {
    format!("v360=input=fisheye:output=equirect:ih_fov=180:iv_fov=180:h_fov=180:v_fov=180:w={side}:h={side}:interp=linear")
}

/// The ffmpeg filter of the `dual` rows: a side x side dual-fisheye frame (two 190° lenses side
/// by side) into the whole sphere, side x side/2, as the dual rows compare (`v360`'s `dfisheye`
/// input picks one lens a pixel, with no blend).
pub fn v360_dual_filter(side: u32) -> String {
    format!("v360=input=dfisheye:output=e:ih_fov=190:iv_fov=190:w={side}:h={}:interp=linear", side / 2)
}

/// ffmpeg's milliseconds a frame for v360 on `frames` copies of `input` (raw frames of
/// `pix_fmt`), piped in raw and out raw like a stream: (time of n frames − time of 1 frame) /
/// (n − 1), so start-up is excluded as it is for defish's stream case. Median, min, max of
/// three runs.
fn ffmpeg_v360(side: u32, pix_fmt: &str, input: &[u8]) -> Option<[f64; 3]> {
    ffmpeg_filter(side, pix_fmt, input, &v360_filter(side))
}

/// [`ffmpeg_v360`] through `filter`, on side x side frames.
fn ffmpeg_filter(side: u32, pix_fmt: &str, input: &[u8], filter: &str) -> Option<[f64; 3]> {
    let n: usize = if side >= 8192 { 4 } else if side >= 4096 { 8 } else { 16 };
    let time = |frames: usize| -> Option<f64> {
        let size = format!("{side}x{side}");
        let t = Instant::now();
        let mut child = Command::new("ffmpeg")
            .args(["-v", "error", "-f", "rawvideo", "-pix_fmt", pix_fmt, "-s", &size, "-i", "-", "-vf", filter])
            .args(["-f", "rawvideo", "-"])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .ok()?;
        let mut stdin = child.stdin.take()?;
        let mut stdout = child.stdout.take()?;
        std::thread::scope(|s| {
            s.spawn(move || {
                for _ in 0..frames {
                    if stdin.write_all(input).is_err() {
                        break;
                    }
                }
            });
            let _ = std::io::copy(&mut stdout, &mut std::io::sink());
        });
        child.wait().ok()?.success().then(|| t.elapsed().as_secs_f64() * 1e3)
    };
    let mut per = Vec::new();
    for _ in 0..3 {
        let (one, many) = (time(1)?, time(n)?);
        per.push(((many - one) / (n - 1) as f64).max(0.0));
    }
    Some(median_min_max(per))
}

/// The table `defish bench` prints.
pub fn table(adapter: &str, cases: &[Case]) -> String {
    let mut s = format!("adapter: {adapter}\n");
    s.push_str("case          size         ms/frame (min-max)       Mpix/s   upload  compute  readback  route    vs ffmpeg\n");
    for c in cases {
        let st = c.shown_stages().map_or("       -        -         -".to_string(), |st| {
            format!("{:7.1}  {:7.1}  {:8.1}", st[0], st[1], st[2])
        });
        s.push_str(&format!(
            "{:<13} {:>5}x{:<5} {:9.1} ({:7.1}-{:7.1}) {:9.1}  {st}  {:<8} {}\n",
            c.name,
            c.width,
            c.height,
            c.ms[0],
            c.ms[1],
            c.ms[2],
            c.mpix_per_s(),
            c.route.map_or("-".to_string(), |r| format!("{r:?}")),
            c.ratio.map_or(String::new(), |r| format!("{r:.2}x")),
        ));
    }
    let gpu = cases.iter().any(|c| c.gpu_stages.is_some());
    s.push_str(if gpu {
        "stages: medians of GPU timestamps around each stage's commands (TIMESTAMP_QUERY), each stage waited for in turn\n"
    } else {
        "stages: medians of host timers, each stage waited for in turn (no GPU timestamps on this adapter: see benches/NOTES.md, step 19)\n"
    });
    s
}

/// Draws megapixels a second against frame size, a line a case name: the SVG document (with
/// the `cli` feature, which brings the plotting crate).
#[cfg(feature = "cli")]
pub fn plot(adapter: &str, cases: &[Case]) -> Result<String, String> {
    use plotters::prelude::*;
    let mut names: Vec<&str> = cases.iter().filter(|c| c.name != "detect").map(|c| c.name.as_str()).collect();
    if names.is_empty() {
        return Err("no remap cases to draw".into());
    }
    names.sort();
    names.dedup();
    let drawn: Vec<&Case> = cases.iter().filter(|c| c.name != "detect").collect();
    let max_y = drawn.iter().map(|c| c.mpix_per_s()).fold(1.0, f64::max) * 1.2;
    // Sizes double from one to the next: the x axis is log2 of the side, labelled in pixels.
    let sides: Vec<f64> = drawn.iter().map(|c| f64::from(c.width).log2()).collect();
    let (lo, hi) = sides.iter().fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    let mut svg = String::new();
    let root = SVGBackend::with_string(&mut svg, (800, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("defish throughput — {adapter}"), ("sans-serif", 18))
        .margin(16)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d((lo - 0.3)..(hi + 0.3), 0f64..max_y)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_labels(((hi - lo).round() as usize + 1).max(2))
        .x_label_formatter(&|x| format!("{:.0}", 2f64.powf(*x)))
        .x_desc("frame side (px, square frames)")
        .y_desc("output megapixels / s")
        .draw()
        .map_err(|e| e.to_string())?;
    for (k, name) in names.iter().enumerate() {
        let colour = Palette99::pick(k).to_rgba();
        let pts: Vec<(f64, f64)> = cases
            .iter()
            .filter(|c| c.name == *name)
            .map(|c| (f64::from(c.width).log2(), c.mpix_per_s()))
            .collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))
            .map_err(|e| e.to_string())?
            .label(name.to_string())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
        chart
            .draw_series(pts.iter().map(|&p| plotters::element::Circle::new(p, 4, colour.filled())))
            .map_err(|e| e.to_string())?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())?;
    drop(chart);
    drop(root);
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median_min_max(vec![3.0, 1.0, 2.0]), [2.0, 1.0, 3.0]);
        assert_eq!(median_min_max(vec![4.0, 1.0, 2.0, 3.0]), [3.0, 1.0, 4.0]);
    }
}

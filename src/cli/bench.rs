//! `defish bench`.

use super::*;

pub(crate) fn bench(cli: &Cli, a: &BenchArgs, log: &Log) -> anyhow::Result<()> {
    use defish::bench;
    // Where the results go is checked before the work, not after it.
    for path in a.json.iter().chain(&a.plot) {
        check_writable(path)?;
    }
    let remapper = open_gpu(cli, log)?;
    let max = remapper.context().max_side();
    if let Some(&bad) = a.sizes.iter().find(|&&s| s > max) {
        return Err(Error::TooLarge { what: "a benchmark frame", width: bad, height: bad, max }.into());
    }
    let adapter = remapper.context().describe();
    if a.compare && !bench::has_ffmpeg() {
        say!("note: ffmpeg is not on PATH; measuring defish alone");
    }
    let settings = bench::Settings { sizes: a.sizes.clone(), compare: a.compare };
    let cases = bench::run(&remapper, &settings, |c| {
        log.say(|| format!("{} {}x{}: {:.1} ms", c.name, c.width, c.height, c.ms[0]));
    })?;
    print_out(&bench::table(&adapter, &cases))?;
    if let Some(path) = &a.json {
        let list: Vec<serde_json::Value> = cases.iter().map(|c| c.to_json(&adapter)).collect();
        let text = serde_json::to_string_pretty(&list)? + "\n";
        write_text(path, &text)?;
    }
    if let Some(path) = &a.plot {
        let svg = bench::plot(&adapter, &cases).map_err(|e| anyhow::anyhow!("cannot draw {}: {e}", path.display()))?;
        write_text(path, &svg)?;
    }
    Ok(())
}

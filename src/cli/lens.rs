//! `defish lens search`: the lens profiles a camera has.

use super::*;

/// `defish lens search WORD...`: every profile matching all the words, one a line (or a JSON
/// array); none is an error saying so.
pub(crate) fn lens_search(a: &LensSearchArgs, log: &Log) -> anyhow::Result<()> {
    let t = Instant::now();
    let db = defish::profiles::Database::open(a.lens_db.as_deref()).map_err(anyhow::Error::msg)?;
    let found = db.search(&a.words);
    log.say(|| format!("{} of {} profiles of {} match, in {:.1} ms", found.len(), db.profiles.len(), db.source, t.elapsed().as_secs_f64() * 1e3));
    if found.is_empty() {
        anyhow::bail!("no lens profile matches '{}' in {}", a.words.join(" "), db.source);
    }
    if a.json {
        let list: Vec<serde_json::Value> = found.iter().map(|p| p.json()).collect();
        print_out(&format!("{}\n", serde_json::Value::Array(list)))?;
    } else {
        let text: String = found.iter().map(|p| p.line() + "\n").collect();
        print_out(&text)?;
    }
    Ok(())
}

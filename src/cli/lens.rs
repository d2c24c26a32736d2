//! `defish lens search`: the lens profiles a camera or lens has, in Gyroflow's database and
//! lensfun's.

use super::*;

/// `defish lens search WORD...`: every profile matching all the words, one a line (or a JSON
/// array), Gyroflow's first, then lensfun's where it is installed; none is an error saying so.
pub(crate) fn lens_search(a: &LensSearchArgs, log: &Log) -> anyhow::Result<()> {
    // The two databases are read side by side.
    let t = Instant::now();
    let (db, lf) = std::thread::scope(|s| {
        let lf = s.spawn(|| (lensfun_db(), t.elapsed()));
        let db = defish::profiles::Database::open(a.lens_db.as_deref()).map_err(anyhow::Error::from);
        (db.map(|d| (d, t.elapsed())), lf.join().expect("reading lensfun's database does not panic"))
    });
    let ((db, db_time), (lf, lf_time)) = (db?, (lf.0?, lf.1));
    let searching = Instant::now();
    let found = db.search(&a.words);
    let searched = searching.elapsed();
    log.say(|| format!("{} of {} profiles of {} match (read in {:.1} ms, searched in {:.1} ms)", found.len(), db.profiles.len(), db.source, db_time.as_secs_f64() * 1e3, searched.as_secs_f64() * 1e3));
    let lenses = lf.map(|l| l.search(&a.words)).unwrap_or_default();
    match lf {
        Some(l) => log.say(|| format!("{} of {} lenses of {} match (read in {:.1} ms)", lenses.len(), l.lenses.len(), l.source, lf_time.as_secs_f64() * 1e3)),
        None => log.say(|| format!("no lensfun lenses: {}", lensfun_where())),
    }
    if found.is_empty() && lenses.is_empty() {
        let lf_text = lf.map_or_else(lensfun_where, |l| l.source.clone());
        anyhow::bail!("no lens profile matches '{}' in {} nor in {lf_text}", a.words.join(" "), db.source);
    }
    if a.json {
        let list: Vec<serde_json::Value> = found.iter().map(|p| p.json()).chain(lenses.iter().map(|l| l.json())).collect();
        print_out(&format!("{}\n", serde_json::Value::Array(list)))?;
    } else {
        let text: String = found.iter().map(|p| p.line() + "\n").chain(lenses.iter().map(|l| l.line() + "\n")).collect();
        print_out(&text)?;
    }
    Ok(())
}

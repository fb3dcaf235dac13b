//! The heading model's ablation, leave one subject out, on a database's own motion index: for
//! each group of clips whose source path starts with one of the given prefixes, a model is
//! fitted on every other clip and scored on the group's (the body's heading against the truth,
//! degrees), raw and smoothed as the runtime smooths it.
//!
//!     cargo run --release --example heading_ablation -- DB.pfdb 001_ 003_ 005_

use std::f64::consts::PI;

use posefield_core::archive;
use posefield_core::tracking::{
    body_yaw, heading_layout, wrapped, ClipTrack, FeatureKind, FeatureLayout, Features,
    HeadingModel, TrackerHistory, HEADING_EXTRA_KINDS, HEADING_KINDS,
};

/// Per-frame errors (degrees) of the model on `clips`: raw, smoothed with time constant `tau`.
fn errors(model: &HeadingModel, clips: &[ClipTrack], rate: f64, tau: f64) -> [Vec<f64>; 3] {
    let mut out = [Vec::new(), Vec::new(), Vec::new()];
    let window = (model.layout.window_s() * rate).ceil() as usize + 2;
    let mut raw = Vec::new();
    let alpha = 1.0 - (-1.0 / (rate * tau)).exp();
    for clip in clips {
        let mut history = TrackerHistory::new(window);
        let (mut yaw, mut smooth) = (0.0, None::<f64>);
        for (f, t) in clip.trackers.iter().enumerate() {
            let now = f as f64 / rate;
            history.push(now, *t);
            let frame = Features::level(t, yaw);
            yaw = frame.yaw;
            let (pred, sure) = model.body_yaw(&frame, &history, now, &mut raw);
            let s = match smooth {
                None => pred,
                Some(s) => s + wrapped(pred - s) * alpha * if conf() { sure.min(1.0) } else { 1.0 },
            };
            smooth = Some(wrapped(s));
            let truth = body_yaw(clip.roots[f].1).unwrap_or(frame.yaw);
            let deg = |a: f64| wrapped(a - truth).abs() * 180.0 / PI;
            out[0].push(deg(if level() {
                body_yaw(t.head.1).unwrap_or(frame.yaw)
            } else {
                frame.yaw
            }));
            out[1].push(deg(pred));
            out[2].push(deg(s));
        }
    }
    out
}

fn quantile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(((v.len() as f64 - 1.0) * q).round() as usize)
        .copied()
        .unwrap_or(f64::NAN)
}

fn run(name: &str, db: &posefield_core::PoseDatabase, groups: &[String], layout: FeatureLayout) {
    let index = db.motion_index().expect("a database with a motion index");
    let rate = index.header.rate_hz;
    let sources = &db.header().sources;
    let of = |c: &ClipTrack, g: &str| {
        let p = &sources[c.clip as usize].path;
        p.rsplit('/').next().unwrap_or(p).starts_with(g)
    };
    let mut line = format!("{name:28} d={:3}", layout.width());
    let mut pooled = [Vec::new(), Vec::new(), Vec::new()];
    for g in groups {
        let (test, train): (Vec<ClipTrack>, Vec<ClipTrack>) =
            index.clips.iter().cloned().partition(|c| of(c, g));
        let model = HeadingModel::fit(&train, layout.clone(), rate, ridge());
        let mut e = errors(&model, &test, rate, tau());
        line += &format!(
            " | {g} head {:5.1}/{:5.1} raw {:5.1}/{:5.1} sm {:5.1}/{:5.1}",
            quantile(&mut e[0], 0.5),
            quantile(&mut e[0], 0.95),
            quantile(&mut e[1], 0.5),
            quantile(&mut e[1], 0.95),
            quantile(&mut e[2], 0.5),
            quantile(&mut e[2], 0.95)
        );
        for k in 0..3 {
            pooled[k].extend_from_slice(&e[k]);
        }
    }
    let [h, r, s] = &mut pooled;
    line += &format!(
        " || pooled head {:5.1}/{:5.1} raw {:5.1}/{:5.1} sm {:5.1}/{:5.1}",
        quantile(h, 0.5),
        quantile(h, 0.95),
        quantile(r, 0.5),
        quantile(r, 0.95),
        quantile(s, 0.5),
        quantile(s, 0.95)
    );
    println!("{line}");
}

fn env(name: &str, default: f64) -> f64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn ridge() -> f64 {
    env("RIDGE", posefield_core::tracking::HEADING_RIDGE)
}

fn conf() -> bool {
    env("CONF", 0.0) > 0.0
}

fn level() -> bool {
    env("LEVEL", 0.0) > 0.0
}

fn tau() -> f64 {
    env("TAU", 0.1)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let db = archive::load(std::path::Path::new(&args[0])).expect("a database");
    let groups = &args[1..];
    use FeatureKind::*;
    let base = HEADING_KINDS.to_vec();
    for w in [0.5, 1.0, 1.5, 2.0] {
        run(
            &format!("base, window {w}"),
            &db,
            groups,
            heading_layout(w, &base),
        );
    }
    for k in HEADING_KINDS {
        let fewer: Vec<_> = base.iter().copied().filter(|&x| x != k).collect();
        run(
            &format!("1 s without {k:?}"),
            &db,
            groups,
            heading_layout(1.0, &fewer),
        );
    }
    for k in HEADING_EXTRA_KINDS {
        let more = [base.clone(), vec![k]].concat();
        run(
            &format!("1 s with {k:?}"),
            &db,
            groups,
            heading_layout(1.0, &more),
        );
    }
    let all = [base.clone(), HEADING_EXTRA_KINDS.to_vec(), vec![HeadRise]].concat();
    run("1 s all kinds", &db, groups, heading_layout(1.0, &all));
}

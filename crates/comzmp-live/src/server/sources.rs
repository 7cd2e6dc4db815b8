//! The sources that feed the hub: the simulated subject, a replayed recording, the UDP line
//! protocol and QTM's real-time server.

use super::*;

pub(super) async fn run_sim(
    mut sim: LiveSim,
    push_m_s2: f64,
    push_every_s: Option<f64>,
    app: Arc<App>,
) {
    let every = push_every_s.filter(|p| p.is_finite() && *p > 0.0);
    let mut pushes = 0u32;
    let dt = sim.dt_s();
    let start = Instant::now();
    let mut done: u64 = 0;
    let mut tick = interval(Duration::from_millis(2));
    tick.set_missed_tick_behavior(MissedTickBehavior::Skip);
    let mut events = Vec::new();
    let mut shutdown = app.shutdown.clone();
    loop {
        tokio::select! {
            _ = tick.tick() => {},
            _ = shutdown.wait_for(|s| *s) => return,
        }
        let due = (start.elapsed().as_secs_f64() / dt) as u64;
        // After a stall (a suspended laptop), skip ahead instead of a burst of old samples.
        if due > done + (1.0 / dt) as u64 {
            done = due - 1;
        }
        let now = Instant::now();
        let mut h = lock(&app.hub);
        if let Some(p) = every
            && sim.time_s() >= p * f64::from(pushes + 1)
        {
            let side = if pushes % 2 == 0 { 1.0 } else { -1.0 };
            pushes += 1;
            h.stop_trial();
            sim.push(side * push_m_s2);
        }
        for r in h.take_requests() {
            match r {
                SourceRequest::Reference(x) => {
                    sim.set_reference(x);
                    // A reference change releases the subject: a new trial from now.
                    h.stop_trial();
                    h.mark_valid_start(sim.time_s());
                }
                SourceRequest::HeightReference(z) => sim.set_height_reference(z),
                SourceRequest::Push(d) => {
                    // The feet do not feel the push: the trial ends where it starts.
                    h.stop_trial();
                    sim.push(d * push_m_s2);
                }
            }
        }
        while done < due {
            let s = sim.step(&mut events);
            h.push_sample(s, now);
            done += 1;
            for e in events.drain(..) {
                match e {
                    SimEvent::ValidStart(t) => {
                        h.stop_trial();
                        h.mark_valid_start(t);
                        h.note(t, "pushed: valid start at the release");
                    }
                    SimEvent::Fell(t) => {
                        h.stop_trial();
                        h.note(t, "fell: held by the spotter");
                    }
                    SimEvent::StandsAgain(t) => h.note(t, "stands again at the reference"),
                }
            }
        }
        publish_if_due(&app, &mut h, Instant::now());
    }
}

pub(super) async fn run_replay(rec: Recording, speed: f64, looped: bool, app: Arc<App>) {
    let n = rec.samples.len();
    if n < 2 {
        return;
    }
    let span = rec.samples[n - 1].t_s + (rec.samples[n - 1].t_s - rec.samples[n - 2].t_s);
    let speed = if speed.is_finite() && speed > 0.0 {
        speed
    } else {
        1.0
    };
    let mut tick = interval(Duration::from_millis(2));
    tick.set_missed_tick_behavior(MissedTickBehavior::Skip);
    let mut shutdown = app.shutdown.clone();
    let mut pass = 0u32;
    loop {
        let offset = f64::from(pass) * span;
        let start = Instant::now();
        let mut i = 0usize;
        let mut valid_marked = false;
        {
            let mut h = lock(&app.hub);
            h.start_trial();
            h.note(
                offset,
                &format!("replay of {} (pass {})", rec.name, pass + 1),
            );
        }
        while i < n {
            tokio::select! {
                _ = tick.tick() => {},
                _ = shutdown.wait_for(|s| *s) => return,
            }
            let due_s = start.elapsed().as_secs_f64() * speed;
            let now = Instant::now();
            let mut h = lock(&app.hub);
            let _ = h.take_requests();
            while i < n && rec.samples[i].t_s <= due_s {
                let mut s = rec.samples[i];
                if !valid_marked && rec.valid_start_s.is_some_and(|v| s.t_s >= v) {
                    h.mark_valid_start(s.t_s + offset);
                    valid_marked = true;
                }
                if rec.valid_end_s.is_some_and(|v| s.t_s > v) && h.trial().running {
                    h.stop_trial();
                }
                s.t_s += offset;
                h.push_sample(s, now);
                i += 1;
            }
            publish_if_due(&app, &mut h, Instant::now());
        }
        lock(&app.hub).stop_trial();
        if !looped {
            return;
        }
        pass += 1;
    }
}

pub(super) async fn run_udp(sock: UdpSocket, app: Arc<App>) {
    let mut buf = vec![0u8; 65_536];
    let mut reader = LineReader::default();
    let mut shutdown = app.shutdown.clone();
    loop {
        let got = tokio::select! {
            r = sock.recv_from(&mut buf) => r,
            _ = shutdown.wait_for(|s| *s) => return,
        };
        let Ok((len, _)) = got else {
            // A socket error (e.g. an ICMP report): do not spin on it.
            tokio::time::sleep(Duration::from_millis(1)).await;
            continue;
        };
        let now = Instant::now();
        let text = String::from_utf8_lossy(&buf[..len]);
        let samples = reader.feed(&text);
        let mut h = lock(&app.hub);
        for s in samples {
            h.push_sample(s, now);
        }
        h.stats.set_udp(&reader.stats);
        let _ = h.take_requests();
        publish_if_due(&app, &mut h, Instant::now());
    }
}

pub(super) async fn run_qtm(opts: crate::qtm::client::QtmOptions, app: Arc<App>) {
    use crate::qtm::client::{QtmStats, run};
    let stats: Arc<std::sync::Mutex<QtmStats>> = Arc::default();
    let sink = {
        let (app, stats) = (app.clone(), stats.clone());
        let mut warned = false;
        Box::new(move |s: crate::line::LiveSample| {
            let now = Instant::now();
            // The client takes the counters' lock only between samples: no wait here.
            let counters = stats
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            let mut h = lock(&app.hub);
            h.push_sample(s, now);
            h.stats.set_qtm(&counters);
            if let Some(w) = counters.frame_warning.as_deref().filter(|_| !warned) {
                h.note(s.t_s, w);
                eprintln!("comzmp live: warning: {w}");
                warned = true;
            }
            drop(counters);
            let _ = h.take_requests();
            publish_if_due(&app, &mut h, Instant::now());
        })
    };
    let addr = opts.addr.clone();
    let result = run(
        opts,
        sink,
        stats.clone(),
        app.shutdown.clone(),
        Duration::from_secs(1),
    )
    .await;
    let counters = stats
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
        .clone();
    let mut h = lock(&app.hub);
    h.stats.set_qtm(&counters);
    if let Err(e) = result {
        let t = h.trial().valid_start_s.unwrap_or(0.0);
        h.note(t, &format!("QTM at {addr}: {e}"));
        eprintln!("comzmp live: QTM at {addr}: {e}");
    }
}

/// The recorder: every quarter second, writes the trials that ended (on a blocking thread, so
/// the source never waits for the disk); at the shutdown it ends the running trial and writes it.
pub(super) async fn run_recorder(mut rec: crate::record::Recorder, app: Arc<App>) {
    let mut tick = interval(Duration::from_millis(250));
    tick.set_missed_tick_behavior(MissedTickBehavior::Skip);
    let mut shutdown = app.shutdown.clone();
    loop {
        let last = tokio::select! {
            _ = tick.tick() => false,
            _ = shutdown.wait_for(|s| *s) => true,
        };
        let done = {
            let mut h = lock(&app.hub);
            if last {
                h.stop_trial();
            }
            h.take_finished_trials()
        };
        for t in done {
            let (r, result) = match tokio::task::spawn_blocking(move || {
                let result = rec.write(&t).cloned();
                (rec, result.map_err(|e| (t.number, e)))
            })
            .await
            {
                Ok(v) => v,
                // The writer panicked: nothing more can be recorded.
                Err(e) => {
                    eprintln!("comzmp live: the recorder stopped: {e}");
                    return;
                }
            };
            rec = r;
            let mut h = lock(&app.hub);
            match result {
                Ok(w) => {
                    h.stats.recorded_trials += 1;
                    if let Some(why) = &w.not_analysable_because {
                        let t = h.latest().map_or(0.0, |s| s.t_s);
                        h.note(
                            t,
                            &format!("recorded {} (not for comzmp run: {why})", w.file),
                        );
                    }
                }
                Err((n, e)) => {
                    h.stats.record_errors += 1;
                    let t = h.latest().map_or(0.0, |s| s.t_s);
                    h.note(t, &format!("trial {n} not recorded: {e}"));
                    eprintln!("comzmp live: trial {n} not recorded: {e}");
                }
            }
        }
        if last {
            return;
        }
    }
}

// The live display fed by QTM's real-time protocol in headless Chromium: start the stand-in QTM
// server (the example fake_qtm: the simulated subject at 1 kHz, pushed every 3 s, as a COM marker
// and a foot plate), then `comzmp live --source qtm:` on it; open both views, check that the
// COM marker moves on the subject view, that the experimenter view's stream runs at 1 kHz, and
// that a trial started and marked valid there feeds the estimate with the physical omega; stopped,
// the trial is recorded (--record) as a C3D file with foot plates that `comzmp process` accepts;
// save a screenshot of each view. Fails on console errors, page errors or requests to other hosts.
// Usage: node check_live_qtm.mjs path/to/comzmp path/to/fake_qtm OUT_DIR
import { chromium } from "playwright-core";
import { spawn, spawnSync } from "node:child_process";
import { failer, firstLine, pageWatcher } from "./live_common.mjs";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";

const [bin, fakeBin, outDir] = process.argv.slice(2);
if (!bin || !fakeBin || !outDir) {
  console.error("usage: node check_live_qtm.mjs path/to/comzmp path/to/fake_qtm OUT_DIR");
  process.exit(2);
}

const fail = failer("check_live_qtm");

const fake = spawn(fakeBin, ["120"], { stdio: ["ignore", "pipe", "inherit"] });
let server;
let browser;
const dir = fs.mkdtempSync(path.join(os.tmpdir(), "comzmp-qtm-"));
try {
  const [, qtmAddr, mass] = await firstLine(fake, /fake QTM on (\S+) \(subject mass ([0-9.]+) kg\)/, "fake_qtm");
  const session = path.join(dir, "session.toml");
  fs.writeFileSync(session, `[subject]\nmass_kg = ${mass}\n[lab]\nlateral_axis = "x"\nvertical_axis = "z"\n` +
    `[com]\nsource = "point"\npoint = "CentreOfMass"\n[plates]\nfeet = [1]\n`);
  server = spawn(bin, ["live", "--source", `qtm:${qtmAddr}`, "--session", session, "--qtm-com", "CentreOfMass",
    "--bind", "127.0.0.1:0", "--duration-s", "180", "--record", path.join(dir, "rec")],
    { stdio: ["ignore", "pipe", "inherit"] });
  const [, base] = await firstLine(server, /serving (http:\/\/[^\s]+\/)/, "comzmp live");
  const host = new URL(base).host;
  browser = await chromium.launch({ executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium", args: ["--no-sandbox"] });
  const problems = [];
  const watch = pageWatcher(problems, host);
  const subject = await browser.newPage({ viewport: { width: 1280, height: 720 } });
  watch(subject, "subject");
  await subject.goto(`${base}subject`, { waitUntil: "load" });
  await subject.waitForFunction(() => window.comzmpLive.frames > 10 && window.comzmpLive.frame.state, null, { timeout: 15000 });
  const comX = async () => { const b = await subject.locator("#com").boundingBox(); return b.x + b.width / 2; };
  // Over 4 s the subject is pushed at least once: the marker moves.
  const xs = [];
  for (let i = 0; i < 40; i++) { xs.push(await comX()); await subject.waitForTimeout(100); }
  const spread = Math.max(...xs) - Math.min(...xs);
  console.log(`subject view (QTM source): COM marker moved over ${spread.toFixed(1)} px in 4 s`);
  if (!(spread > 5)) fail(`the COM marker did not move (${spread} px)`);
  const exp = await browser.newPage({ viewport: { width: 1280, height: 1000 } });
  watch(exp, "experimenter");
  await exp.goto(`${base}experimenter`, { waitUntil: "load" });
  await exp.waitForFunction(() => window.comzmpLive.frames > 5, null, { timeout: 15000 });
  const hello = await exp.evaluate(() => window.comzmpLive.hello);
  if (!String(hello.source).startsWith("qtm")) fail(`the experimenter view shows source ${hello.source}`);
  await exp.click("#trial-start");
  await exp.click("#valid-start");
  await exp.waitForFunction(() => window.comzmpLive.frame.state.estimate.samples > 3000, null, { timeout: 20000 });
  const f = await exp.evaluate(() => window.comzmpLive.frame);
  const e = f.state.estimate;
  console.log(`experimenter view: ${f.rate_hz.toFixed(0)} Hz stream, trial ${f.trial.number}, estimate from ${e.samples} samples (S1/S2/S3 ${e.samples_per_mode.join("/")}), omega ${e.omega.toFixed(3)} (${e.omega_physical ? "physical" : "fitted"})`);
  if (Math.abs(f.rate_hz - 1000) > 1) fail(`the stream's rate is ${f.rate_hz} Hz, not 1 kHz`);
  if (!e.omega_physical) fail("the estimate's omega is not the physical one although the stream carries the force");
  const stats = await (await fetch(`${base}api/stats`)).json();
  console.log(`server: ${stats.qtm_frames} QTM frames, ${stats.qtm_malformed} malformed, ${stats.qtm_connections} connections; sample to frame leaving: median ${(stats.latency_p50_us / 1000).toFixed(2)} ms, p99 ${(stats.latency_p99_us / 1000).toFixed(2)} ms`);
  if (!(stats.qtm_frames > 5000)) fail(`only ${stats.qtm_frames} QTM frames`);
  // The trial ends: it is written, listed and analysable (the plates' lateral force came through).
  await exp.click("#trial-stop");
  await exp.waitForFunction(() => window.comzmpLive.frame.stats.recorded_trials >= 1, null, { timeout: 10000 });
  const manifest = path.join(dir, "rec", "session.toml");
  if (!fs.readFileSync(manifest, "utf8").includes('file = "trial_001.c3d"')) fail("the recorded trial is not listed in session.toml");
  const est = JSON.parse(fs.readFileSync(path.join(dir, "rec", "trial_001_estimate.json"), "utf8"));
  // The frame arrives before the page draws it (the tables are drawn on the next animation
  // frame): wait for the text, not for the frame alone.
  const written = "recording: 1 trials written";
  const drawn = await exp
    .waitForFunction((w) => document.getElementById("stats").textContent.includes(w), written, { timeout: 5000 })
    .then(() => true, () => false);
  if (!drawn) fail(`the experimenter view does not show the recording: ${await exp.locator("#stats").textContent()}`);
  const processed = spawnSync(bin, ["process", manifest, "--out", path.join(dir, "processed")], { encoding: "utf8" });
  if (processed.status !== 0) fail(`comzmp process on the recording: ${processed.stderr}`);
  console.log(`recorded: trial_001.c3d (${est.trial.frames} frames at ${est.trial.point_rate_hz} Hz, ${est.trial.analog_per_frame} plate samples a frame), listed; comzmp process accepts it`);
  await subject.screenshot({ path: path.join(outDir, "live-qtm-subject.png") });
  await exp.screenshot({ path: path.join(outDir, "live-qtm-experimenter.png"), fullPage: true });
  console.log(`${problems.length} problems`);
  for (const p of problems) console.log(`  ${p}`);
  if (problems.length) fail("the pages had problems");
  console.log(`screenshots in ${outDir}`);
} finally {
  if (browser) await browser.close();
  if (server) server.kill("SIGTERM");
  fake.kill("SIGTERM");
  fs.rmSync(dir, { recursive: true, force: true });
}

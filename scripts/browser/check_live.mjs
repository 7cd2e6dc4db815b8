// The live display in headless Chromium (Debian's /usr/bin/chromium): start `comzmp live --source
// sim` on a free loopback port, open the subject view and check that the COM marker moves, set a
// new reference from the experimenter view and check that the subject view shows it and the
// simulated subject goes there, push the subject and check that the estimate gets samples, and save
// a screenshot of each view; then open a page served from another origin (another port) that tries
// the live WebSocket and check that it is refused while the views (same origin) stay connected.
// Fails on console errors, page errors or requests to other hosts.
// Usage: node check_live.mjs path/to/comzmp OUT_DIR
import { chromium } from "playwright-core";
import { spawn } from "node:child_process";
import { failer, firstLine, pageWatcher } from "./live_common.mjs";
import path from "node:path";
import http from "node:http";

const [bin, outDir] = process.argv.slice(2);
if (!bin || !outDir) {
  console.error("usage: node check_live.mjs path/to/comzmp OUT_DIR");
  process.exit(2);
}

const fail = failer("check_live");

const server = spawn(bin, ["live", "--source", "sim", "--bind", "127.0.0.1:0", "--duration-s", "180"], {
  stdio: ["ignore", "pipe", "inherit"],
});
let browser;
try {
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
  const refX = async () => { const b = await subject.locator("#reference").boundingBox(); return b.x + b.width / 2; };
  // The marker moves with the sway: sample its screen position for 2 s.
  const xs = [];
  for (let i = 0; i < 20; i++) { xs.push(await comX()); await subject.waitForTimeout(100); }
  const spread = Math.max(...xs) - Math.min(...xs);
  console.log(`subject view: COM marker moved over ${spread.toFixed(2)} px in 2 s (sway)`);
  if (!(spread > 0.5)) fail(`the COM marker did not move (${spread} px)`);

  const exp = await browser.newPage({ viewport: { width: 1280, height: 1000 } });
  watch(exp, "experimenter");
  await exp.goto(`${base}experimenter`, { waitUntil: "load" });
  await exp.waitForFunction(() => window.comzmpLive.frames > 5, null, { timeout: 15000 });
  const ref0 = await refX();
  const target = 0.06;
  await exp.fill("#ref-input", String(target));
  await exp.click("#ref-set");
  await subject.waitForFunction((t) => Math.abs(window.comzmpLive.frame.reference_m - t) < 1e-9, target, { timeout: 5000 });
  await subject.waitForTimeout(200);
  const ref1 = await refX();
  console.log(`reference set to ${target} m from the experimenter view: subject view target moved ${(ref1 - ref0).toFixed(1)} px`);
  if (!(ref1 - ref0 > 20)) fail("the reference marker did not move right");
  // The simulated subject follows the displayed reference.
  await subject.waitForFunction((t) => Math.abs(window.comzmpLive.frame.state.x_m - t) < 0.01, target, { timeout: 10000 });
  const gap = Math.abs((await comX()) - ref1);
  console.log(`the simulated subject reached the new reference: COM marker ${gap.toFixed(1)} px from the target`);
  if (!(gap < 40)) fail("the COM marker is not at the new reference");
  // Keys on the subject view move the reference too.
  await subject.keyboard.press("ArrowLeft");
  await subject.waitForFunction((t) => Math.abs(window.comzmpLive.frame.reference_m - t) < 1e-9, target - 0.01, { timeout: 5000 });
  console.log("the Left key moved the reference by -1 cm");
  // Height reference from the experimenter view.
  await exp.fill("#zref-input", "1.25");
  await exp.click("#zref-set");
  await subject.waitForFunction(() => window.comzmpLive.frame.height_reference_m === 1.25, null, { timeout: 5000 });
  await subject.waitForSelector("#zref", { state: "visible" });
  // Pushes (sim): each starts a trial whose valid start is the push's release; the estimate gets samples.
  for (const dir of ["#push-right", "#push-left", "#push-right"]) {
    await exp.click(dir);
    await exp.waitForTimeout(2500);
  }
  await exp.waitForFunction(() => window.comzmpLive.frame.state.estimate.samples > 500, null, { timeout: 10000 });
  const f = await exp.evaluate(() => window.comzmpLive.frame);
  console.log(`after 3 pushes: trial ${f.trial.number}, valid start at ${f.trial.valid_start_s.toFixed(2)} s, estimate from ${f.state.estimate.samples} samples: omega ${f.state.estimate.omega?.toFixed(2)}`);
  if (!f.trial.valid_state) fail("no valid-start marker");
  await exp.waitForTimeout(1500);
  await subject.screenshot({ path: path.join(outDir, "live-subject.png") });
  await exp.screenshot({ path: path.join(outDir, "live-experimenter.png"), fullPage: true });
  // A page from another origin (a second server on another port, as another site would be) must
  // not open the WebSocket: it would move the reference the subject follows and read the COM.
  const wsUrl = `${base.replace(/^http/, "ws")}ws`;
  const foreign = http.createServer((_req, res) => {
    res.writeHead(200, { "content-type": "text/html" });
    res.end(`<!doctype html><title>foreign</title><script>
      window.result = "pending";
      const ws = new WebSocket(${JSON.stringify(wsUrl)});
      ws.onopen = () => { window.result = "open"; ws.send(JSON.stringify({ cmd: "reference", x_m: -0.1 })); };
      ws.onclose = () => { if (window.result === "pending") window.result = "refused"; };
    </script>`);
  });
  await new Promise((r) => foreign.listen(0, "127.0.0.1", r));
  const foreignPage = await browser.newPage();
  await foreignPage.goto(`http://127.0.0.1:${foreign.address().port}/`, { waitUntil: "load" });
  await foreignPage.waitForFunction(() => window.result !== "pending", null, { timeout: 10000 });
  const verdict = await foreignPage.evaluate(() => window.result);
  foreign.close();
  console.log(`a page from another origin opening the WebSocket: ${verdict}`);
  if (verdict !== "refused") fail("a page from another origin opened the live WebSocket");
  const still = await subject.evaluate(() => window.comzmpLive.frames);
  await subject.waitForFunction((n) => window.comzmpLive.frames > n + 5, still, { timeout: 5000 });
  console.log("the same-origin views kept receiving frames");
  const stats = await (await fetch(`${base}api/stats`)).json();
  if (!(stats.ws_refused_origin >= 1)) fail(`the server counted ${stats.ws_refused_origin} refused origins`);
  console.log(`server: ${stats.clients} clients, ${stats.frames_sent} frames sent, ${stats.frames_skipped} skipped, ${stats.ws_commands} commands, oldest frame at sending ${(stats.max_send_age_us / 1000).toFixed(1)} ms`);
  console.log(`${problems.length} problems`);
  for (const p of problems) console.log(`  ${p}`);
  if (problems.length) fail("the pages had problems");
  console.log(`screenshots in ${outDir}`);
} finally {
  if (browser) await browser.close();
  server.kill("SIGTERM");
}

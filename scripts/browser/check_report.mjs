// Open a comzmp HTML report in headless Chromium (Debian's /usr/bin/chromium) and fail on console
// errors, page errors, any request other than the file itself, or text of a figure (legends, labels,
// ticks) that the figure's own bounds clip; save a screenshot.
// Usage: node check_report.mjs REPORT.html SCREENSHOT.png (SHOT_HEIGHT=px sets the viewport height)
import { chromium } from "playwright-core";
import { pathToFileURL } from "node:url";
import path from "node:path";

const [report, shot] = process.argv.slice(2);
if (!report || !shot) {
  console.error("usage: node check_report.mjs REPORT.html SCREENSHOT.png");
  process.exit(2);
}
const url = pathToFileURL(path.resolve(report)).href;
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
  args: ["--no-sandbox"],
});
const height = Number(process.env.SHOT_HEIGHT ?? 900);
const page = await browser.newPage({ viewport: { width: 1200, height } });
const problems = [];
page.on("console", (m) => {
  if (m.type() === "error" || m.type() === "warning") problems.push(`console ${m.type()}: ${m.text()}`);
});
page.on("pageerror", (e) => problems.push(`page error: ${e.message}`));
page.on("request", (r) => {
  if (r.url() !== url) problems.push(`request: ${r.url()}`);
});
await page.goto(url, { waitUntil: "load" });
const svgs = await page.locator("svg").count();
// Every text element of every figure must lie inside its SVG's drawing area (1 px of slack).
const clipped = await page.evaluate(() => {
  const out = [];
  document.querySelectorAll("svg").forEach((svg, k) => {
    const box = svg.getBoundingClientRect();
    const title = svg.closest("figure")?.querySelector("figcaption")?.textContent?.slice(0, 60) ?? `figure ${k + 1}`;
    svg.querySelectorAll("text").forEach((t) => {
      const r = t.getBoundingClientRect();
      if (r.width === 0 && r.height === 0) return;
      if (r.left < box.left - 1 || r.right > box.right + 1 || r.top < box.top - 1 || r.bottom > box.bottom + 1) {
        out.push(`${title}: text "${t.textContent.slice(0, 40)}" clipped (${r.left.toFixed(0)}..${r.right.toFixed(0)} x ${r.top.toFixed(0)}..${r.bottom.toFixed(0)} outside ${box.left.toFixed(0)}..${box.right.toFixed(0)} x ${box.top.toFixed(0)}..${box.bottom.toFixed(0)})`);
      }
    });
  });
  return out;
});
problems.push(...clipped);
const title = await page.title();
await page.screenshot({ path: shot, fullPage: false });
await browser.close();
console.log(`${report}: "${title}", ${svgs} inline SVG figures, ${problems.length} problems`);
for (const p of problems) console.log(`  ${p}`);
if (problems.length > 0 || svgs === 0) process.exit(1);

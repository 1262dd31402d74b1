// Browser test of the web page: headless Debian Chromium driven by playwright-core.
// MENISCUS_URL is the running server (scripts/browser-test.sh starts one). Exits non-zero on failure.
import { chromium } from "playwright-core";
import { mkdtempSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";

const BASE = process.env.MENISCUS_URL || "http://127.0.0.1:8080";
const SHOT = process.env.MENISCUS_SCREENSHOT || "";
const profile = mkdtempSync(join(tmpdir(), "meniscus-chromium-"));
let failures = 0, passes = 0;
function check(cond, what) {
  if (cond) { passes++; console.log("ok   " + what); } else { failures++; console.log("FAIL " + what); }
}

const ctx = await chromium.launchPersistentContext(profile, {
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  headless: true,
  args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync"],
  viewport: { width: 1280, height: 1100 },
});
const errors = [];
try {
  const page = ctx.pages()[0] || (await ctx.newPage());
  page.on("pageerror", (e) => errors.push("pageerror: " + e.message));
  page.on("console", (m) => { if (m.type() === "error") errors.push("console: " + m.text()); });
  await page.goto(BASE + "/", { waitUntil: "load" });
  // Presets come from the API.
  await page.waitForFunction(() => document.querySelectorAll("#preset option").length > 0, null, { timeout: 10000 });
  const presets = await page.$$eval("#preset option", (o) => o.map((x) => x.textContent));
  check(presets.includes("stratified") && presets.includes("hydrostatic"), `presets listed: ${presets.join(", ")}`);
  // A small two-phase preset with walls.
  await page.selectOption("#preset", "stratified");
  await page.fill("#params input[name=resolution]", "32");
  await page.fill("#params input[name=end]", "2");
  await page.click("#submit");
  await page.waitForFunction(() => /queued/.test(document.querySelector("#submit-msg").textContent), null, { timeout: 10000 });
  const jobId = await page.evaluate(() => window.meniscus.jobId);
  check(/^[0-9a-f]+$/.test(jobId || ""), `job submitted: ${jobId}`);
  // Live: a frame drawn on the canvas and diagnostics in the plot while it runs or right after.
  await page.waitForFunction(() => window.meniscus.framesDrawn > 0 && window.meniscus.diags.length >= 2, null, { timeout: 30000 });
  const first = await page.evaluate(() => ({ diags: window.meniscus.diags.length, finished: window.meniscus.finished, status: document.getElementById("view-status").textContent }));
  const firstDiags = first.diags;
  check(!first.finished && first.diags < 11, `live: drawn while the job runs (${first.diags} of 11 records, status ${first.status})`);
  // Pixels of the particle canvas: both phase colours present (blue #3b82f6, orange #f97316).
  const pixels = await page.evaluate(() => {
    const c = document.getElementById("particles");
    const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
    let blue = 0, orange = 0, wall = 0;
    for (let i = 0; i < d.length; i += 4) {
      const [r, g, b] = [d[i], d[i + 1], d[i + 2]];
      if (Math.abs(r - 59) < 20 && Math.abs(g - 130) < 20 && Math.abs(b - 246) < 20) blue++;
      if (Math.abs(r - 249) < 20 && Math.abs(g - 115) < 20 && Math.abs(b - 22) < 20) orange++;
      if (Math.abs(r - 51) < 12 && Math.abs(g - 65) < 12 && Math.abs(b - 85) < 12) wall++;
    }
    return { blue, orange, wall };
  });
  check(pixels.blue > 500 && pixels.orange > 500, `canvas shows both phases (blue ${pixels.blue}, orange ${pixels.orange} px)`);
  check(pixels.wall > 500, `canvas shows the walls (${pixels.wall} px)`);
  // The diagnostics keep coming while it runs.
  await page.waitForFunction((n) => window.meniscus.diags.length > n, firstDiags, { timeout: 30000 });
  check(true, "more diagnostics arrive live");
  // Wait for the end, then check the plot and the replay slider.
  await page.waitForFunction(() => window.meniscus.finished, null, { timeout: 60000 });
  await page.waitForFunction(() => !document.getElementById("replay").disabled, null, { timeout: 10000 });
  const info = await page.evaluate(() => ({
    diags: window.meniscus.diags.length,
    count: document.getElementById("diag-count").textContent,
    status: document.getElementById("view-status").textContent,
    plotLen: window.meniscus.diagPlot.data[0].length,
    angleLen: window.meniscus.anglePlot.data[0].length,
  }));
  check(info.status === "completed", `status shown: ${info.status}`);
  const quiet = await page.evaluate(() => document.getElementById("view-warnings").hidden);
  check(quiet, "no warnings badge for a run without warnings");
  check(info.diags === 11 && info.count === "11 records", `all 11 diagnostics records received (${info.count}; ${firstDiags} when first drawn)`);
  check(info.plotLen === 11 && info.angleLen === 11, `plots hold 11 points (${info.plotLen}, ${info.angleLen})`);
  // The diagnostics series is drawn: pixels of its colour (#059669) on the uPlot canvas.
  const plotPx = await page.evaluate(() => {
    const c = document.querySelector("#plot-diag canvas");
    const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4) if (Math.abs(d[i] - 5) < 30 && Math.abs(d[i + 1] - 150) < 30 && Math.abs(d[i + 2] - 105) < 30) n++;
    return n;
  });
  check(plotPx > 100, `diagnostics curve drawn (${plotPx} px)`);
  // The contact-angle plot: the heavy layer meets the side walls, the engine reports its
  // angle there (contact_angle_left/right), drawn in the left (#2563eb) or right (#dc2626)
  // series colour (a flat layer gives both the same angle: the right line covers the left).
  const anglePx = await page.evaluate(() => {
    const c = document.querySelector("#plot-angles canvas");
    const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
    let n = 0;
    const near = (i, r, g, b) => Math.abs(d[i] - r) < 30 && Math.abs(d[i + 1] - g) < 30 && Math.abs(d[i + 2] - b) < 30;
    for (let i = 0; i < d.length; i += 4) if (near(i, 37, 99, 235) || near(i, 220, 38, 38)) n++;
    return n;
  });
  const angleKeys = await page.evaluate(() => Object.keys(window.meniscus.diags[window.meniscus.diags.length - 1]).filter((k) => /contact_angle/.test(k)));
  check(anglePx > 100 && angleKeys.includes("contact_angle_left"), `contact-angle curve drawn (${anglePx} px; keys ${angleKeys.join(", ")})`);
  // Replay: the slider goes back to frame 0 (t = 0).
  const max = await page.$eval("#replay", (r) => Number(r.max));
  check(max === 10, `replay slider over 11 stored frames (max ${max})`);
  await page.$eval("#replay", (r) => { r.value = "0"; r.dispatchEvent(new Event("input")); });
  await page.waitForFunction(() => /^frame 0 /.test(document.getElementById("frame-info").textContent), null, { timeout: 10000 });
  check(true, "replay shows frame 0");
  // Colour by pressure: the legend shows a range.
  await page.selectOption("#colour", "pressure");
  const lo = await page.$eval("#legend-lo", (e) => e.textContent);
  check(lo !== "" && !Number.isNaN(Number(lo)), `pressure legend (${lo})`);
  // Colour by the level set of the two-phase job: negative outside, positive inside the drop.
  await page.selectOption("#colour", "level_set");
  const [llo, lhi] = await page.evaluate(() => [Number(document.getElementById("legend-lo").textContent), Number(document.getElementById("legend-hi").textContent)]);
  check(llo < 0 && lhi > 0, `level-set legend spans the interface (${llo} .. ${lhi})`);
  // The job list shows it as completed.
  await page.waitForFunction((id) => { const b = document.querySelector(`tr[data-id="${id}"] .badge`); return b && b.textContent === "completed"; }, jobId, { timeout: 10000 })
    .then(() => check(true, "job list row shows completed"), () => check(false, "job list row shows completed"));
  // The validation report (scripts/browser-test.sh writes a small one into the data dir):
  // the table has a row per run with its status and met column, and the plots are loaded.
  await page.waitForFunction(() => window.meniscus.report && document.querySelectorAll("#report-table tbody tr").length > 0, null, { timeout: 10000 });
  const rep = await page.evaluate(() => ({
    rows: [...document.querySelectorAll("#report-table tbody tr")].map((r) => [...r.cells].map((c) => c.textContent)),
    runs: window.meniscus.report.cases.reduce((n, c) => n + c.runs.length, 0),
    plots: window.meniscus.report.plots.length,
  }));
  check(rep.rows.length === rep.runs && rep.rows.every((r) => r[0] === "static-drop" && ["yes", "no"].includes(r[11])),
    `report table: ${rep.rows.length} runs (${rep.rows.map((r) => r[2] + " " + r[7] + " " + r[9] + " " + r[11]).join("; ")})`);
  await page.waitForFunction((n) => document.querySelectorAll("#report-plots img").length === n && [...document.querySelectorAll("#report-plots img")].every((i) => i.complete && i.naturalWidth > 0), rep.plots, { timeout: 10000 })
    .then(() => check(rep.plots >= 3, `report plots shown (${rep.plots})`), () => check(false, "report plots shown"));
  // A run whose numbers are not a result: Bond 100 at R0/dx 8 (two steps; the capillary length is
  // 0.82 spacings where the drop meets the floor). Selected in the job list, the page shows its
  // summary's warning beside the status.
  const warnedId = await page.evaluate(async () => {
    const r = await fetch("/api/v1/jobs", { method: "POST", headers: { "content-type": "application/json" },
      body: JSON.stringify({ preset: "sessile-drop", params: { bond: 100, density_out: 0.1, resolution: 8, "time.end": 2e-3, "output.interval": 1e-3 } }) });
    return (await r.json()).id;
  });
  await page.waitForFunction((id) => { const b = document.querySelector(`tr[data-id="${id}"] .badge`); return b && b.textContent === "completed"; }, warnedId, { timeout: 60000 });
  await page.evaluate((id) => document.querySelector(`tr[data-id="${id}"] td`).click(), warnedId);
  await page.waitForFunction(() => { const b = document.getElementById("view-warnings"); return !b.hidden && /capillary_length_unresolved/.test(b.textContent) && /0\.82 spacings/.test(b.title); }, null, { timeout: 15000 })
    .then(() => check(true, "warnings badge shows the run's warning (capillary_length_unresolved)"), () => check(false, "warnings badge shows the run's warning"));
  if (SHOT) await page.screenshot({ path: SHOT, fullPage: true });
} catch (e) {
  failures++;
  console.log("FAIL " + (e && e.stack ? e.stack : e));
} finally {
  await ctx.close();
  rmSync(profile, { recursive: true, force: true });
}
check(errors.length === 0, `no page errors${errors.length ? ": " + errors.join("; ") : ""}`);
console.log(`${passes} passed, ${failures} failed`);
process.exit(failures ? 1 : 0);

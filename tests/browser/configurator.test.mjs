// The configurator page at / in Debian's chromium (playwright-core), against the real showroomd
// with the validation layer: the page loads, a frame appears, switching a variant changes the
// picture, dragging orbits, a click picks a part and shows its name; the quality and rung menus
// list what the server reports, choosing a rung changes the passes shown, a small budget makes
// the server pick cheaper rungs, a set-up option changes the picture, the depth AOV's legend
// matches the depth EXR, the ladder panel shows a point per rung, an uploaded environment is
// chosen and changes the picture, keys orbit, the frame follows the window, and a refused
// message shows its error in the page.
//   node tests/browser/configurator.test.mjs /path/to/showroomd
import { spawn } from "node:child_process";
import assert from "node:assert/strict";
import { chromium } from "playwright-core";
import { inflateSync } from "node:zlib";
import { viewPixels, meanDiff } from "./view_pixels.mjs";

const daemonPath = process.argv[2] || process.env.SHOWROOMD_PATH;
assert.ok(daemonPath, "give the showroomd path as the first argument");

function startDaemon() {
  return new Promise((resolve, reject) => {
    const proc = spawn(daemonPath, ["--port", "0", "--validation"], { stdio: ["ignore", "pipe", "inherit"] });
    let out = "";
    const timer = setTimeout(() => reject(new Error("showroomd did not start: " + out)), 30000);
    proc.stdout.on("data", d => {
      out += d;
      const m = out.match(/listening on (http:\/\/[\d.]+:\d+)/);
      if (m) { clearTimeout(timer); resolve({ proc, url: m[1] }); }
    });
    proc.on("exit", code => reject(new Error("showroomd exited with " + code)));
  });
}

// One float channel of a ZIP-compressed scanline EXR, decoded here with node's zlib (the page
// decodes with the browser's DecompressionStream): the truth the page's legend is checked against.
function exrChannel(buffer, wanted) {
  const b = Buffer.from(buffer);
  let at = 8;
  const text = () => { const e = b.indexOf(0, at); const t = b.toString("latin1", at, e); at = e + 1; return t; };
  const channels = [];
  let compression = 0, win;
  for (let name = text(); name; name = text()) {
    text();
    const size = b.readInt32LE(at), start = at + 4;
    if (name === "channels") {
      at = start;
      for (let c = text(); c; c = text()) { channels.push({ name: c, type: b.readInt32LE(at) }); at += 16; }
    } else if (name === "compression") compression = b[start];
    else if (name === "dataWindow") win = [0, 4, 8, 12].map(k => b.readInt32LE(start + k));
    at = start + size;
  }
  assert.ok(channels.every(c => c.type === 2), "float channels");
  const width = win[2] - win[0] + 1, height = win[3] - win[1] + 1, lines = compression === 3 ? 16 : 1;
  const out = new Float32Array(width * height), index = channels.findIndex(c => c.name === wanted);
  assert.ok(index >= 0, wanted + " is in the EXR");
  for (let k = 0; k < Math.ceil(height / lines); ++k) {
    const offset = Number(b.readBigUInt64LE(at + 8 * k)), y0 = b.readInt32LE(offset) - win[1], size = b.readInt32LE(offset + 4);
    const rows = Math.min(lines, height - y0);
    let data = b.subarray(offset + 8, offset + 8 + size);
    if (size < rows * width * 4 * channels.length) {
      const t = inflateSync(data);
      for (let i = 1; i < t.length; ++i) t[i] = (t[i - 1] + t[i] - 128) & 255;
      data = Buffer.alloc(t.length);
      const h = (t.length + 1) >> 1;
      for (let i = 0; i < t.length; ++i) data[i] = i & 1 ? t[h + (i >> 1)] : t[i >> 1];
    }
    for (let r = 0; r < rows; ++r)
      for (let x = 0; x < width; ++x) out[(y0 + r) * width + x] = data.readFloatLE(((r * channels.length + index) * width + x) * 4);
  }
  return out;
}

// A Radiance .hdr of one colour, flat (not run-length) scanlines of RGBE texels.
function radianceHdr(w, h, rgb) {
  const m = Math.max(...rgb), e = Math.ceil(Math.log2(m) + 1e-6), scale = 256 / 2 ** e;
  const texel = [...rgb.map(c => Math.floor(c * scale)), e + 128];
  const head = Buffer.from(`#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y ${h} +X ${w}\n`, "latin1");
  const body = Buffer.alloc(w * h * 4);
  for (let i = 0; i < w * h; ++i) body.set(texel, i * 4);
  return Buffer.concat([head, body]);
}

const { proc, url } = await startDaemon();
let browser;
let failed = false;
try {
  browser = await chromium.launch({
    executablePath: "/usr/bin/chromium",
    args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync"],
  });
  const page = await browser.newPage({ viewport: { width: 900, height: 640 } });
  const pageErrors = [];
  page.on("pageerror", e => pageErrors.push(String(e)));
  await page.goto(url + "/?scene=default");
  assert.equal(await page.title(), "Showroom configurator");

  // A frame appears.
  await page.waitForFunction(() => window.showroom.frames >= 1 && window.showroom.lastFrame, null, { timeout: 60000 });
  await page.waitForFunction(() => document.getElementById("view").naturalWidth === 512, null, { timeout: 30000 });
  const first = await page.evaluate(() => window.showroom.lastFrame);
  assert.equal(first.format, "webp", "Chromium has WebP: the page streams it");
  assert.equal(first.width, 512);
  assert.ok(first.passes.some(p => p.name === "gbuffer"), "the frame header lists the passes");
  // The orbit message sent on open has been applied.
  await page.waitForFunction(() => window.showroom.lastFrame.seq >= 1, null, { timeout: 60000 });
  const before = await viewPixels(page);

  // The variant menu is filled from the scene; switching it changes the picture.
  const variants = await page.$$eval("#variant option", os => os.map(o => o.value));
  assert.deepEqual(variants, ["", "blue paint", "chrome"]);
  const framesBefore = await page.evaluate(() => window.showroom.frames);
  await page.selectOption("#variant", "chrome");
  await page.waitForFunction(n => window.showroom.frames > n && window.showroom.lastFrame.seq >= 2, framesBefore, { timeout: 60000 });
  await page.waitForFunction(() => document.getElementById("view").complete);
  const after = await viewPixels(page);
  const diff = meanDiff(before, after);
  assert.ok(diff > 0.5, `the chrome variant should change the picture (mean abs diff ${diff.toFixed(3)})`);

  // Dragging orbits the camera: new frames with later seqs.
  const seqBeforeDrag = await page.evaluate(() => window.showroom.lastFrame.seq);
  const box = await page.locator("#view").boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width / 2 + 80, box.y + box.height / 2 + 10, { steps: 8 });
  await page.mouse.up();
  await page.waitForFunction(s => window.showroom.lastFrame.seq > s, seqBeforeDrag, { timeout: 60000 });

  // While the view rests the server refines it: frames with more samples, and the page says how many.
  await page.waitForFunction(() => window.showroom.lastFrame.samples >= 4, null, { timeout: 60000 });
  const refined = await page.evaluate(() => window.showroom.lastFrame);
  assert.ok((await page.textContent("#samples")).includes(`${refined.samples} samples`),
            `the page shows the sample count (${refined.samples})`);
  assert.ok(refined.effects.aa.startsWith("samples-"), `a refined frame names its aa rung: ${JSON.stringify(refined.effects)}`);

  // A click picks the part under the cursor and the page shows its name.
  await page.mouse.click(box.x + box.width / 2, box.y + box.height * 0.55);
  await page.waitForFunction(() => window.showroom.lastPick, null, { timeout: 60000 });
  const pick = await page.evaluate(() => window.showroom.lastPick);
  assert.ok(pick.node !== null, "the middle of the view is on the floor or a sphere, not the background");
  const shown = await page.textContent("#picked");
  assert.ok(shown.includes(pick.name), `the page shows the picked part's name (${pick.name}): ${shown}`);

  // The menus list what the server reports: the quality levels of its option table, and per
  // effect auto, its rungs and off.
  await page.waitForFunction(() => window.showroom.catalogReady, null, { timeout: 30000 });
  const catalog = (await (await fetch(url + "/v1/effects")).json()).effects;
  const spec = await (await fetch(url + "/v1/openapi.json")).json();
  const qualityEnum = spec.paths["/v1/stream"].get["x-stream-messages"].find(p => p.name === "quality").schema.enum;
  assert.deepEqual(await page.$$eval("#quality option", os => os.map(o => o.value)), qualityEnum);
  for (const e of catalog) {
    const shown = await page.$$eval(`#effect-${e.name} option`, os => os.map(o => o.value));
    assert.deepEqual(shown, ["auto", ...e.rungs.map(r => r.name), "off"], `the ${e.name} menu`);
  }
  const frameAfter = n => page.waitForFunction(k => window.showroom.lastFrame.seq >= k, n, { timeout: 120000 });
  const sentSeq = () => page.evaluate(() => window.showroom.lastSent);
  await frameAfter(await sentSeq());
  const balanced = await page.evaluate(() => window.showroom.lastFrame);
  await page.waitForFunction(() => document.getElementById("view").complete);
  const hbaoImage = await viewPixels(page);

  // Choosing a rung: the frame runs it, and the page shows it among the effects and the passes.
  await page.selectOption("#effect-ao", "ssao");
  await frameAfter(await sentSeq());
  const ssao = await page.evaluate(() => window.showroom.lastFrame);
  await page.waitForFunction(() => document.getElementById("view").complete);
  await new Promise(r => setTimeout(r, 200));
  const rungDiff = meanDiff(hbaoImage, await viewPixels(page));
  assert.ok(rungDiff > 0.05, `ao:ssao changes the frame (mean abs diff ${rungDiff.toFixed(3)})`);
  assert.equal(ssao.effects.ao, "ssao", JSON.stringify(ssao.effects));
  assert.ok((await page.textContent("#ran")).includes("ao=ssao"), await page.textContent("#ran"));
  // Read together: a refined frame may have come since.
  const [shownPasses, barPasses] = await page.evaluate(() => [window.showroom.lastFrame.passes.map(p => p.name),
                                                              [...document.querySelectorAll("#bar span")].map(s => s.dataset.pass)]);
  assert.deepEqual(barPasses, shownPasses, "the bar shows the shown frame's passes");
  assert.notDeepEqual(ssao.passes.map(p => p.name).filter(n => n.startsWith("ao.")),
                      balanced.passes.map(p => p.name).filter(n => n.startsWith("ao.")), "ssao runs other passes than hbao");
  await page.selectOption("#effect-ao", "auto");
  await frameAfter(await sentSeq());

  // A small budget: the server picks cheaper rungs (or none) for every effect, as shown.
  // aa's samples are the stream's refinement while the view rests, not the quality's.
  const ran = effects => Object.fromEntries(Object.entries(effects).filter(([k]) => k !== "aa"));
  const rank = (name, rung) => catalog.find(e => e.name === name).rungs.findIndex(r => r.name === rung);
  await page.$eval("#budget", el => { el.value = "0"; el.dispatchEvent(new Event("input")); el.dispatchEvent(new Event("change")); });
  assert.equal(await page.textContent("#budget-value"), "0.5 ms");
  await frameAfter(await sentSeq());
  const cheap = await page.evaluate(() => window.showroom.lastFrame);
  assert.notDeepEqual(ran(cheap.effects), ran(balanced.effects), "a 0.5 ms budget changes the rungs");
  for (const [name, rung] of Object.entries(ran(cheap.effects)))
    assert.ok(name in balanced.effects && rank(name, rung) <= rank(name, balanced.effects[name]), `${name}=${rung} is no costlier`);
  const shownEffects = await page.textContent("#ran");
  assert.equal(shownEffects, "effects: " + (Object.keys(cheap.effects).length ?
               Object.entries(cheap.effects).map(([k, v]) => `${k}=${v}`).join(", ") : "none"));
  await page.$eval("#budget", el => { el.value = "100"; el.dispatchEvent(new Event("change")); });
  await frameAfter(await sentSeq());
  assert.deepEqual(ran((await page.evaluate(() => window.showroom.lastFrame)).effects), ran(balanced.effects),
                   "no budget: the quality's rungs");

  // A set-up option from the server's table: the tone mapper changes the picture.
  await page.click("#setup-panel summary");
  const toneMappers = await page.$$eval("#opt-tonemap option", os => os.map(o => o.value));
  assert.deepEqual(toneMappers, spec.paths["/v1/stream"].get["x-stream-messages"].find(p => p.name === "tonemap").schema.enum);
  await page.waitForFunction(() => document.getElementById("view").complete);
  const aces = await viewPixels(page);
  await page.selectOption("#opt-tonemap", "linear");
  await frameAfter(await sentSeq());
  await page.waitForFunction(() => document.getElementById("view").complete);
  await new Promise(r => setTimeout(r, 200));
  const linear = await viewPixels(page);
  const toneDiff = meanDiff(aces, linear);
  assert.ok(toneDiff > 0.5, `tonemap=linear changes the picture (mean abs diff ${toneDiff.toFixed(3)})`);

  // The outputs menu lists the option table's; the depth AOV shows in false colour with a legend
  // whose range is the depth EXR's for the same view (over the pixels with geometry) within 1%.
  const outputs = spec.paths["/v1/stream"].get.parameters.find(p => p.name === "output").schema["x-choices"];
  assert.deepEqual(await page.$$eval("#output option", os => os.map(o => o.value)), outputs);
  const eye = [2.2, 1.4, 2.9], target = [0, 0.25, 0];
  await page.evaluate(c => window.showroom.send({ camera: c }), { eye, target });
  await page.selectOption("#output", "depth");
  await frameAfter(await sentSeq());
  const legend = await page.evaluate(() => window.showroom.legend);
  assert.equal(legend && legend.output, "depth", JSON.stringify(legend));
  const z = exrChannel(await (await fetch(`${url}/v1/render?scene=default&width=512&height=512&eye=${eye}&target=${target}&output=depth`)).arrayBuffer(), "Z");
  let zmin = Infinity, zmax = -Infinity;
  for (const v of z) if (v > 0) { zmin = Math.min(zmin, v); zmax = Math.max(zmax, v); }
  assert.ok(Math.abs(legend.min - zmin) <= 0.01 * zmin && Math.abs(legend.max - zmax) <= 0.01 * zmax,
            `legend ${legend.min}..${legend.max} against the EXR's ${zmin}..${zmax}`);
  // The page's decoding, checked on its own: at a pixel (the copper sphere's centre: the stage is not
  // the scene's, so a pick of the floor misses), its depth is the traced pick's point along the view axis.
  const picksBefore = await page.evaluate(() => window.showroom.lastPick);
  await page.evaluate(() => window.showroom.send({ pick: { x: 256, y: 211 } }));
  await page.waitForFunction(p => window.showroom.lastPick !== p, picksBefore, { timeout: 60000 });
  const hit = await page.evaluate(() => window.showroom.lastPick);
  assert.ok(hit.position, "the pixel is on geometry");
  const axis = target.map((t, i) => t - eye[i]), len = Math.hypot(...axis);
  const along = hit.position.reduce((a, p, i) => a + (p - eye[i]) * axis[i] / len, 0);
  const decoded = (await page.evaluate(() => window.showroom.aovAt(256, 211))).Z;
  assert.ok(Math.abs(decoded - along) <= 1e-3 * along, `the page decoded depth ${decoded} where the pick says ${along}`);
  const legendText = await page.textContent("#legend-text");
  assert.ok(legendText.includes(legend.min.toPrecision(5)) && legendText.includes(legend.max.toPrecision(5)), legendText);
  await page.selectOption("#output", "node_id");
  await frameAfter(await sentSeq());
  assert.equal((await page.evaluate(() => window.showroom.legend)).output, "node_id");
  await page.selectOption("#output", "color");
  await frameAfter(await sentSeq());
  assert.equal(await page.isHidden("#legend"), true, "no legend over the colour");

  // The ladder panel at this view: progress while it runs, then the server's chart with one
  // point per rung, and the table with a heat map per rung.
  await page.click("#ladder-panel summary");
  await page.selectOption("#ladder-effect", "shadows");
  await page.fill("#ladder-frames", "1");
  await page.selectOption("#ladder-truth", "model");  // the effect's own reference: seconds, not the path tracer's
  await page.click("#ladder-run");
  await page.waitForFunction(() => window.showroom.lastLadder, null, { timeout: 240000 });
  const ladder = await page.evaluate(() => window.showroom.lastLadder);
  assert.equal(ladder.effect, "shadows");
  assert.equal(ladder.truth, "model");
  const steps = await page.evaluate(() => window.showroom.ladderSteps);
  assert.equal(steps, ladder.rungs.length + 1, "a progress message per step was shown");
  assert.equal(await page.$$eval("#ladder-chart svg circle", cs => cs.length), ladder.rungs.length, "one point per rung");
  assert.equal(await page.$$eval("#ladder-table tr", rs => rs.length), ladder.rungs.length + 1);
  const heat = await page.$$eval("#ladder-table img", is => is.map(i => i.src.slice(0, 22)));
  assert.deepEqual(heat, ladder.rungs.map(() => "data:image/png;base64,"));
  assert.equal(await page.isDisabled("#ladder-run"), false);

  // An environment uploaded from the page: it joins the menu, is chosen, and changes the picture.
  await page.waitForFunction(() => document.getElementById("view").complete);
  const studio = await viewPixels(page);
  await page.setInputFiles("#env-upload", { name: "red.hdr", mimeType: "image/vnd.radiance", buffer: radianceHdr(16, 8, [4, 0.2, 0.2]) });
  await page.waitForFunction(() => document.getElementById("opt-env").value.length === 40, null, { timeout: 30000 });
  const envId = await page.$eval("#opt-env", s => s.value);
  const listed = (await (await fetch(url + "/v1/environments")).json()).map(e => e.id);
  assert.ok(listed.includes(envId), `the uploaded environment ${envId} is stored`);
  await frameAfter(await sentSeq());
  await page.waitForFunction(() => document.getElementById("view").complete);
  await new Promise(r => setTimeout(r, 200));
  const red = await viewPixels(page);
  const envDiff = meanDiff(studio, red);
  assert.ok(envDiff > 0.5, `the red environment changes the picture (mean abs diff ${envDiff.toFixed(3)})`);

  // The arrow keys orbit, + zooms: new frames.
  await page.evaluate(() => document.activeElement && document.activeElement.blur());
  const yaw = await page.evaluate(() => window.showroom.orbit.yaw), dist = await page.evaluate(() => window.showroom.orbit.distance);
  await page.keyboard.press("ArrowLeft");
  await page.keyboard.press("+");
  await frameAfter(await sentSeq());
  const moved = await page.evaluate(() => window.showroom.orbit);
  assert.ok(moved.yaw !== yaw && moved.distance < dist, `keys orbit and zoom: ${JSON.stringify(moved)}`);

  // The frame follows the window: a smaller viewport, a smaller frame (a size message).
  await page.setViewportSize({ width: 760, height: 520 });
  await page.waitForFunction(() => window.showroom.lastFrame.width !== 512, null, { timeout: 60000 });
  const resized = await page.evaluate(() => window.showroom.lastFrame);
  const area = await page.evaluate(() => [document.querySelector("main").clientWidth, document.querySelector("main").clientHeight]);
  assert.ok(resized.width <= area[0] && resized.height <= area[1] && resized.width > 256, `${resized.width}x${resized.height} in ${area}`);

  // A refused message: the server's error text appears in the page.
  await page.evaluate(() => window.showroom.send({ effects: { ao: "bogus" } }));
  await page.waitForFunction(() => document.getElementById("status").className === "error", null, { timeout: 30000 });
  const refused = await page.textContent("#status");
  assert.ok(refused.includes("bogus") && refused.includes("hbao-8"), `the page shows the server's error: ${refused}`);

  const state = await page.evaluate(() => window.showroom);
  assert.equal(state.errors.length, 1, "only the refused message's error reached the page: " + JSON.stringify(state.errors));
  assert.deepEqual(pageErrors, [], "no script error");
  const health = await (await fetch(url + "/healthz")).json();
  assert.equal(health.validation.messages, 0, "the daemon's validation layer stayed quiet");
  console.log(`ok: frames ${state.frames}, variant diff ${diff.toFixed(2)}, picked ${pick.name}, ` +
              `budget 0.5 ms ran ${JSON.stringify(cheap.effects)}, tonemap diff ${toneDiff.toFixed(2)}, ` +
              `depth legend ${legend.min.toFixed(4)}..${legend.max.toFixed(4)} (EXR ${zmin.toFixed(4)}..${zmax.toFixed(4)}), ` +
              `shadows ladder of ${ladder.rungs.length} rungs (reference ${(ladder.reference.ms / 1000).toFixed(1)} s), ` +
              `env diff ${envDiff.toFixed(2)}, resized to ${resized.width}x${resized.height}, ssao diff ${rungDiff.toFixed(2)}`);
} catch (e) {
  failed = true;
  console.error("FAIL:", e);
} finally {
  if (browser) await browser.close();
  proc.kill("SIGTERM");
}
process.exit(failed ? 1 : 0);

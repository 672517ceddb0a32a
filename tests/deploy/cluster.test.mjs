// scripts/cluster.sh 3: three showroomd replicas (validation layer on) sharing one --scene-dir and
// token file behind Debian's nginx, configured from the Ingresses (deploy/local/nginx-conf.sh).
// Real parts only: the daemons, nginx, and the configurator page in Debian's chromium.
//   1. Affinity: 30 scenes uploaded through the balancer (unhashed: any replica), each rendered
//      3 times through it right after its upload (never a 404): by every replica's /metrics, each
//      scene's frames are all on one replica, and the scenes spread over all three.
//   2. Failover: two pages stream scenes of one replica, each in a state of its own (camera,
//      variant, a material override, an effect, its size); that replica is killed (SIGKILL)
//      during a loop of renders. Every render is answered 200 (nginx's one retry), both pages
//      reconnect, say so, and show a frame of their restored state within 5 s.
//   3. Rolling restart (SIGHUP to cluster.sh: SIGTERM one replica at a time) under renders,
//      uploads-then-renders and the two streams: no request fails (a 429/503 with Retry-After
//      asked again counts as answered, and is counted), showroom-batch --server through the
//      balancer finishes every run, and the pages come back.
// Prints the figures: failover time, the orphaned scene's cold load, the restart's duration.
//   node tests/deploy/cluster.test.mjs /path/to/showroomd [/path/to/showroom-batch]
import { spawn } from "node:child_process";
import { mkdtempSync, readFileSync, writeFileSync, rmSync } from "node:fs";
import { createServer } from "node:net";
import os from "node:os";
import path from "node:path";
import assert from "node:assert/strict";
import { fileURLToPath } from "node:url";

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "../..");
const { chromium } = await import(path.join(root, "tests/browser/node_modules/playwright-core/index.mjs"));
const { viewPixels: pixels, meanDiff } = await import(path.join(root, "tests/browser/view_pixels.mjs"));
const daemonPath = process.argv[2] || process.env.SHOWROOMD_PATH;
assert.ok(daemonPath, "give the showroomd path as the first argument");
const batchPath = process.argv[3] || path.join(path.dirname(daemonPath), "showroom-batch");

const kToken = "cluster-test-admin-token";
const auth = { Authorization: "Bearer " + kToken };
const sleep = ms => new Promise(ok => setTimeout(ok, ms));
const now = () => performance.now();
const log = (...a) => console.log("cluster.test:", ...a);

// A free block of four ports (the balancer, then the replicas), away from the ephemeral range.
async function freeBase() {
  const free = p => new Promise(ok => {
    const s = createServer().once("error", () => ok(false)).listen(p, "127.0.0.1", () => s.close(() => ok(true)));
  });
  for (let tries = 0; tries < 50; ++tries) {
    const base = 20000 + 4 * Math.floor(Math.random() * 2500);
    if ((await Promise.all([0, 1, 2, 3].map(k => free(base + k)))).every(Boolean)) return base;
  }
  throw new Error("no four free ports");
}

// A box of one colour as a GLB, with two KHR_materials_variants ("red", "blue") and a material
// named "paint": `i` makes every scene's bytes (so its id) its own.
function boxGlb(i) {
  const p = [], n = [], idx = [];
  const faces = [[0, 1], [0, -1], [1, 1], [1, -1], [2, 1], [2, -1]];
  for (const [axis, sign] of faces) {
    const u = (axis + 1) % 3, v = (axis + 2) % 3, base = p.length / 3;
    for (const [a, b] of [[-1, -1], [1, -1], [1, 1], [-1, 1]]) {
      const q = [0, 0, 0];
      q[axis] = 0.5 * sign; q[u] = 0.5 * a; q[v] = 0.5 * b * sign;
      p.push(...q);
      const m = [0, 0, 0]; m[axis] = sign; n.push(...m);
    }
    idx.push(base, base + 1, base + 2, base, base + 2, base + 3);
  }
  const pos = Buffer.from(new Float32Array(p).buffer), nor = Buffer.from(new Float32Array(n).buffer);
  const ind = Buffer.from(new Uint16Array(idx).buffer);
  const bin = Buffer.concat([pos, nor, ind, Buffer.alloc((4 - ind.length % 4) % 4)]);
  const hue = i / 30, c = k => 0.25 + 0.6 * Math.abs(Math.sin(Math.PI * (hue + k / 3)));
  const gltf = {
    asset: { version: "2.0", generator: "cluster.test " + i },
    extensionsUsed: ["KHR_materials_variants"],
    extensions: { KHR_materials_variants: { variants: [{ name: "red" }, { name: "blue" }] } },
    scene: 0, scenes: [{ nodes: [0] }], nodes: [{ mesh: 0, name: "box" }],
    materials: [
      { name: "paint", pbrMetallicRoughness: { baseColorFactor: [c(0), c(1), c(2), 1], metallicFactor: 0, roughnessFactor: 0.5 } },
      { name: "red", pbrMetallicRoughness: { baseColorFactor: [0.8, 0.05, 0.05, 1], metallicFactor: 0, roughnessFactor: 0.4 } },
      { name: "blue", pbrMetallicRoughness: { baseColorFactor: [0.05, 0.1, 0.8, 1], metallicFactor: 0, roughnessFactor: 0.4 } },
    ],
    meshes: [{ primitives: [{ attributes: { POSITION: 0, NORMAL: 1 }, indices: 2, material: 0,
      extensions: { KHR_materials_variants: { mappings: [{ material: 1, variants: [0] }, { material: 2, variants: [1] }] } } }] }],
    buffers: [{ byteLength: bin.length }],
    bufferViews: [{ buffer: 0, byteOffset: 0, byteLength: pos.length, target: 34962 },
                  { buffer: 0, byteOffset: pos.length, byteLength: nor.length, target: 34962 },
                  { buffer: 0, byteOffset: pos.length + nor.length, byteLength: ind.length, target: 34963 }],
    accessors: [{ bufferView: 0, componentType: 5126, count: p.length / 3, type: "VEC3", min: [-0.5, -0.5, -0.5], max: [0.5, 0.5, 0.5] },
                { bufferView: 1, componentType: 5126, count: n.length / 3, type: "VEC3" },
                { bufferView: 2, componentType: 5123, count: idx.length, type: "SCALAR" }],
  };
  let json = Buffer.from(JSON.stringify(gltf));
  json = Buffer.concat([json, Buffer.alloc((4 - json.length % 4) % 4, 0x20)]);
  const head = Buffer.alloc(12), jh = Buffer.alloc(8), bh = Buffer.alloc(8);
  head.writeUInt32LE(0x46546c67, 0); head.writeUInt32LE(2, 4); head.writeUInt32LE(12 + 8 + json.length + 8 + bin.length, 8);
  jh.writeUInt32LE(json.length, 0); jh.writeUInt32LE(0x4e4f534a, 4);
  bh.writeUInt32LE(bin.length, 0); bh.writeUInt32LE(0x004e4942, 4);
  return Buffer.concat([head, jh, json, bh, bin]);
}

// --- the cluster ---------------------------------------------------------------------------
const base = await freeBase();
const dir = mkdtempSync(path.join(os.tmpdir(), "showroom-cluster-"));
writeFileSync(path.join(dir, "tokens.in"), kToken + " admin\n", { mode: 0o600 });
const lb = `http://127.0.0.1:${base}`;
const replicaUrl = k => `http://127.0.0.1:${base + k}`;
const cluster = spawn(path.join(root, "scripts/cluster.sh"),
                      ["--port", String(base), "--dir", dir, "--tokens", path.join(dir, "tokens.in"), "3", "--", "--validation", "--quiet"],
                      { env: { ...process.env, SHOWROOMD: daemonPath }, stdio: ["ignore", "pipe", "inherit"] });
let clusterOut = "";
const clusterLines = [];
cluster.stdout.on("data", d => {
  clusterOut += d;
  for (const line of String(d).split("\n").filter(Boolean)) { clusterLines.push(line); console.log(line); }
});
const clusterSays = (re, ms) => new Promise((ok, fail) => {
  const t0 = now();
  const poll = () => {
    const m = clusterOut.match(re);
    if (m) return ok(m);
    if (cluster.exitCode !== null) return fail(new Error("cluster.sh exited: " + clusterOut));
    if (now() - t0 > ms) return fail(new Error(`cluster.sh did not say ${re} in ${ms} ms: ${clusterOut}`));
    setTimeout(poll, 50);
  };
  poll();
});
const pidOf = k => Number(readFileSync(path.join(dir, `replica-${k}.pid`), "utf8"));

// Requests: what each answered, and how many a client asked again (a 429/502/503/504 with
// Retry-After, as showroom-batch --server and the page do).
const stats = { answered: 0, failed: [], retried: 0 };
async function request(url, init = {}, { retry = false } = {}) {
  for (let attempt = 0; ; ++attempt) {
    let r, body;
    try {
      r = await fetch(url, { ...init, headers: { ...auth, ...(init.headers || {}) } });
      body = Buffer.from(await r.arrayBuffer());
    } catch (e) {
      stats.failed.push(`${init.method || "GET"} ${url.replace(lb, "")}: ${e.cause?.code || e.message}`);
      return { status: 0 };
    }
    if (retry && attempt < 4 && [429, 502, 503, 504].includes(r.status)) {
      stats.retried++;
      await sleep(1000 * Math.min(Number(r.headers.get("retry-after")) || 1, 5));
      continue;
    }
    stats.answered++;
    return { status: r.status, headers: r.headers, body };
  }
}
const renderOf = (id, extra = "") => `${lb}/v1/render?scene=${id}&width=48&height=48&quality=off${extra}`;

async function sceneFrames() {  // replica k -> { id: frames } from its /metrics
  const out = {};
  for (const k of [1, 2, 3]) {
    const text = await (await fetch(replicaUrl(k) + "/metrics", { headers: auth })).text();
    out[k] = {};
    for (const m of text.matchAll(/^showroom_scene_frames_total\{scene="([0-9a-f]{40})"\} (\d+)/gm)) out[k][m[1]] = Number(m[2]);
  }
  return out;
}

let browser, failed = false;
// Stopped from outside (ctest's timeout) or past its own bound: the cluster goes down with it.
const bail = why => {
  console.error("cluster.test: " + why + "; stopping the cluster");
  cluster.kill("SIGTERM");
  setTimeout(() => process.exit(1), 5000);
  cluster.once("exit", () => process.exit(1));
};
process.once("SIGTERM", () => bail("SIGTERM"));
process.once("SIGINT", () => bail("SIGINT"));
const t = setTimeout(() => bail("past 400 s"), 400000);
try {
  await clusterSays(/cluster: ready in [\d.]+ s/, 90000);

  // --- 1. affinity ----------------------------------------------------------------------------
  const ids = [];
  const t1 = now();
  for (let i = 0; i < 30; ++i) {
    const up = await request(lb + "/v1/scenes", { method: "POST", headers: { "Content-Type": "model/gltf-binary" }, body: boxGlb(i) });
    assert.ok(up.status === 201 || up.status === 200, `upload ${i}: ${up.status} ${up.body}`);
    const id = JSON.parse(up.body).id;
    ids.push(id);
    // At once, through the balancer: the replica the hash picks reads it from the shared folder.
    const renders = await Promise.all([0, 1, 2].map(() => request(renderOf(id))));
    for (const r of renders) assert.equal(r.status, 200, `render of upload ${i} (${id}) right after it: ${r.status} ${r.body}`);
  }
  log(`30 uploads and 90 renders through the balancer in ${((now() - t1) / 1000).toFixed(1)} s`);
  const frames = await sceneFrames();
  const owner = {};
  for (const id of ids) {
    const on = [1, 2, 3].filter(k => frames[k][id]);
    assert.equal(on.length, 1, `scene ${id} was rendered on replicas ${on} (${JSON.stringify(on.map(k => frames[k][id]))})`);
    assert.equal(frames[on[0]][id], 3, `scene ${id}: 3 frames on replica ${on[0]}`);
    owner[id] = on[0];
  }
  const spread = [1, 2, 3].map(k => ids.filter(id => owner[id] === k).length);
  log(`affinity: every scene's 3 renders on one replica; scenes per replica ${spread.join(", ")}`);
  assert.ok(spread.every(n => n > 0), "the scenes spread over all three replicas: " + spread);

  // --- 2. failover ----------------------------------------------------------------------------
  const victim = [1, 2, 3].reduce((a, k) => (spread[k - 1] > spread[a - 1] ? k : a), 1);
  const orphans = ids.filter(id => owner[id] === victim);
  assert.ok(orphans.length >= 3, "the victim owns 3 scenes or more");
  browser = await chromium.launch({
    executablePath: "/usr/bin/chromium",
    args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync"],
  });
  const pageErrors = [];
  async function openPage(id, viewport) {
    const page = await browser.newPage({ viewport: { width: 900, height: 640 } });
    page.on("pageerror", e => pageErrors.push(String(e)));
    await page.goto(`${lb}/?scene=${id}#token=${kToken}`);
    await page.waitForFunction(() => window.showroom.frames >= 1 && window.showroom.catalogReady, null, { timeout: 60000 });
    // A small window: the page sends a size message (its frames follow the view's area).
    await page.setViewportSize(viewport);
    await page.waitForFunction(() => window.showroom.lastFrame.width < 512, null, { timeout: 30000 });
    return page;
  }
  const settled = async page => {  // the newest frame answers the last message, and is shown
    await page.waitForFunction(() => window.showroom.lastFrame && window.showroom.lastFrame.seq >= window.showroom.lastSent, null, { timeout: 60000 })
      .catch(async e => {
        throw new Error("no frame for the last message: " + await page.evaluate(() => JSON.stringify({
          sent: window.showroom.lastSent, frame: window.showroom.lastFrame && window.showroom.lastFrame.seq, errors: window.showroom.errors,
          status: document.getElementById("status").textContent })));
      });
    await page.waitForFunction(() => document.getElementById("view").complete);
    return pixels(page);
  };
  // Two states: each page changes the camera, the variant, a material, an effect and its size.
  const pages = [await openPage(orphans[0], { width: 540, height: 240 }), await openPage(orphans[1], { width: 500, height: 262 })];
  const looks = [];
  for (const [n, page] of pages.entries()) {
    // No refinement: the frame a state gives is then one picture, the same on any replica.
    await page.evaluate(() => window.showroom.send({ refine: false, camera: { orbit: window.showroom.orbit } }));
    const plain = await settled(page);
    await page.keyboard.press("ArrowLeft");
    await page.keyboard.press("ArrowUp");
    await page.selectOption("#variant", n ? "blue" : "red");
    await page.evaluate(n => window.showroom.send({ material: { name: n ? "blue" : "red", roughnessFactor: 0.15, baseColorFactor: n ? [0.1, 0.7, 0.2, 1] : [0.9, 0.6, 0.1, 1] } }), n);
    const effect = await page.$$eval("#effects select", s => s.map(x => x.id).find(id => id === "effect-ao") || s[0].id);
    await page.selectOption("#" + effect, "off");
    await page.selectOption("#quality", "draft");  // part of the state, and lighter frames for the new replica
    const look = await settled(page);
    assert.ok(meanDiff(plain, look) > 3, `page ${n}: its state changes the picture (${meanDiff(plain, look).toFixed(2)})`);
    const size = await page.evaluate(() => [document.getElementById("view").naturalWidth, document.getElementById("view").naturalHeight]);
    assert.ok(size[0] <= 256 && size[1] <= 256, `page ${n}: a test frame of 256x256 or less (${size})`);
    looks.push({ look, size });
  }

  // The probe: an orphan no survivor holds in memory (it took the upload to the victim, which
  // nginx's round robin does for about a third), so its first render after the kill must read it
  // from the folder. The loops leave it alone until then.
  const loadedOn = async (k, id) =>
    (await (await fetch(replicaUrl(k) + "/v1/scenes", { headers: auth })).json()).scenes.some(x => x.id === id && x.loaded);
  let probeId = null;
  for (const id of orphans.slice(2))
    if (!(await Promise.all([1, 2, 3].filter(k => k !== victim).map(k => loadedOn(k, id)))).some(Boolean)) { probeId = id; break; }
  // Renders through the balancer while the replica dies: no client retry here, nginx's only.
  let looping = true;
  const loopIds = ids.filter(id => id !== probeId);
  const loop = async w => {
    for (let i = w; looping; i += 2) {
      const id = loopIds[i % loopIds.length];
      const r = await request(renderOf(id));
      if (r.status !== 200) stats.failed.push(`render ${id}: ${r.status} ${r.body}`);
    }
  };
  const loops = [loop(0), loop(1)];
  await sleep(1500);
  const killedAt = now();
  process.kill(pidOf(victim), "SIGKILL");
  // The first render of a scene the dead replica owned: answered by the replica the ring picks next.
  const probe = await request(renderOf(probeId || orphans[2]));
  const failoverMs = now() - killedAt;
  assert.equal(probe.status, 200, `an orphaned scene, right after the kill: ${probe.status} ${probe.body}`);
  const stages = probe.headers.get("x-showroom-stages");
  const stage = k => Number((stages.match(new RegExp(k + ";dur=([\\d.]+)")) || [0, NaN])[1]);
  log(`failover: SIGKILL of replica ${victim} to the first 200 of a scene it owned: ${failoverMs.toFixed(0)} ms; ` +
      `its cold load on the next replica: read from --scene-dir and decoded ${stage("import").toFixed(1)} ms, uploaded ${stage("upload").toFixed(1)} ms`);
  if (probeId) assert.ok(stage("import") > 0, "the orphaned scene was read from the shared folder on its new replica: " + stages);
  else log("every orphan was in a survivor's memory already (it took the upload): the folder read is not checked this run");
  const again = await request(renderOf(probeId || orphans[2]));
  assert.equal(again.status, 200);
  // Unless the killed replica is back already (cluster.sh restarts it after 1 s) and read it too.
  if (!new RegExp(`replica ${victim}: back`).test(clusterOut))
    assert.match(again.headers.get("x-showroom-stages"), /^import;dur=0,/, "a second render finds the scene loaded");
  for (const [n, page] of pages.entries()) {
    await page.waitForFunction(() => window.showroom.reconnects >= 1 && window.showroom.lastFrame.seq >= window.showroom.restoredSeq,
                               null, { timeout: Math.max(5000 - (now() - killedAt), 500) })
      .catch(() => { throw new Error(`page ${n} did not show a restored frame within 5 s of the kill`); });
    const back = now() - killedAt;
    await page.waitForFunction(() => document.getElementById("view").complete);
    const d = meanDiff(looks[n].look, await pixels(page));
    const banner = await page.textContent("#connection");
    log(`page ${n}: restored frame ${back.toFixed(0)} ms after the kill; difference from its state before ${d.toFixed(3)}; it says "${banner}"`);
    assert.ok(d < 1.5, `page ${n}: the restored frame is its state's (mean abs diff ${d.toFixed(3)})`);
    assert.match(banner, /reconnected after [\d.]+ s; restored scene, camera, variant (red|blue), 1 material override, effects, size \d+x\d+/);
    assert.ok(await page.isVisible("#connection"), "the page says it reconnected, on screen");
  }
  await clusterSays(new RegExp(`replica ${victim}: back`), 30000);
  await sleep(1000);
  looping = false;
  await Promise.all(loops);
  assert.deepEqual(stats.failed, [], "every render during the failover answered 200");
  log(`failover: ${stats.answered} requests answered, none failed`);

  // --- 3. rolling restart ---------------------------------------------------------------------
  const before = { ...stats };
  let rolling = true, uploads = 0;
  looping = true;
  // showroom-batch --server through the balancer, run after run: it retries as it says it does.
  writeFileSync(path.join(dir, "box.glb"), boxGlb(7));
  writeFileSync(path.join(dir, "manifest.json"), JSON.stringify({
    scenes: { box: "box.glb" },
    jobs: [0, 1, 2, 3].map(k => ({ name: "view" + k, scene: "box", width: 48, height: 48, quality: "off", camera: { orbit: { yaw: 90 * k, pitch: 20, distance: 3 } } })),
  }));
  const batchRuns = [];
  const runBatch = () => new Promise(ok => {
    const p = spawn(batchPath, [path.join(dir, "manifest.json"), "--out", path.join(dir, "batch-out"), "--server", lb, "--token", kToken],
                    { stdio: ["ignore", "ignore", "pipe"] });
    let err = "";
    p.stderr.on("data", d => (err += d));
    p.on("exit", code => ok({ code, retries: (err.match(/asking again/g) || []).length, err }));
  });
  const busy = [loop(0), loop(1), (async () => {
    while (rolling) batchRuns.push(await runBatch());
  })(), (async () => {
    for (let i = 100; rolling; ++i) {
      const up = await request(lb + "/v1/scenes", { method: "POST", headers: { "Content-Type": "model/gltf-binary" }, body: boxGlb(i) },
                               { retry: true });
      if (up.status !== 201 && up.status !== 200) { stats.failed.push(`upload ${i}: ${up.status} ${up.body}`); continue; }
      const r = await request(renderOf(JSON.parse(up.body).id), {}, { retry: true });
      if (r.status !== 200) stats.failed.push(`render of upload ${i}: ${r.status} ${r.body}`);
      uploads++;
    }
  })()];
  const reconnectsBefore = await Promise.all(pages.map(p => p.evaluate(() => window.showroom.reconnects)));
  await sleep(1000);
  cluster.kill("SIGHUP");
  const rolled = await clusterSays(/rolled 3 replicas in ([\d.]+) s/, 120000);
  for (const [n, page] of pages.entries()) {
    await page.waitForFunction(k => window.showroom.reconnects > k && window.showroom.lastFrame.seq >= window.showroom.restoredSeq,
                               reconnectsBefore[n], { timeout: 30000 })
      .catch(() => { throw new Error(`page ${n} did not come back after the rolling restart`); });
  }
  await sleep(1000);
  looping = false, rolling = false;
  await Promise.all(busy);
  log(`rolling restart: ${rolled[1]} s for 3 replicas; ${stats.answered - before.answered} requests answered ` +
      `(${uploads} uploads each rendered at once), ${stats.retried - before.retried} asked again after a 429/503, ${stats.failed.length} failed`);
  assert.deepEqual(stats.failed, [], "no request failed during the rolling restart");
  log(`showroom-batch --server: ${batchRuns.length} runs of 4 jobs, exit codes ${batchRuns.map(r => r.code).join(" ")}, ` +
      `${batchRuns.reduce((a, r) => a + r.retries, 0)} retries`);
  assert.ok(batchRuns.length >= 1, "showroom-batch ran during the rolling restart");
  for (const r of batchRuns) assert.equal(r.code, 0, "a showroom-batch run during the rolling restart: " + r.err);
  for (const [n, page] of pages.entries()) {
    await page.waitForFunction(() => document.getElementById("view").complete);
    const d = meanDiff(looks[n].look, await pixels(page));
    assert.ok(d < 1.5, `page ${n}: its state after the rolling restart (mean abs diff ${d.toFixed(3)})`);
  }
  assert.deepEqual(pageErrors, [], "no script error in the pages");
  for (const k of [1, 2, 3]) {
    const h = await (await fetch(replicaUrl(k) + "/healthz")).json();
    assert.equal(h.validation.messages, 0, `replica ${k}: no validation message`);
    assert.equal(h.validation.nonfinite_values, 0, `replica ${k}: no NaN or Inf pixel`);
  }
  // The streams' upgrades as nginx saw them: which replica took each, after how many tries.
  for (const line of readFileSync(path.join(dir, "nginx-access.log"), "utf8").split("\n"))
    if (line.includes("/v1/stream")) log("nginx: " + line.replace(/access_token=[^& ]*/, "access_token=…"));
  log("passed");
} catch (e) {
  failed = true;
  console.error(e);
  for (const f of ["nginx-error.log", "replica-1.log", "replica-2.log", "replica-3.log"]) {
    try { console.error(`--- ${f} (tail)\n` + readFileSync(path.join(dir, f), "utf8").split("\n").slice(-15).join("\n")); } catch {}
  }
} finally {
  clearTimeout(t);
  if (browser) await browser.close();
  cluster.kill("SIGTERM");
  await new Promise(ok => (cluster.exitCode !== null ? ok() : cluster.once("exit", ok)));
  if (!failed) rmSync(dir, { recursive: true, force: true });
}
process.exit(failed ? 1 : 0);

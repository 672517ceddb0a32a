// Issue 40's benchmark: the same models rendered by three.js in Debian's chromium (WebGL on
// SwiftShader: render + readPixels) and by showroomd over HTTP (PNG), in one run, at 1024x768,
// with the same camera rule. Prints every frame, not only the median, so bimodal timings show.
//   node bench/threejs/compare.mjs --showroomd build/bin/showroomd [--showroomd OLD_BUILD ...]
//        [--levels off,draft,balanced,high] [--frames 8] [--warmup 3] [--width 1024 --height 768]
//        [--threejs bare,full] [--query EXTRA] MODEL.glb|MODEL.gltf ...
// showroomd's figure is the sum of its passes' GPU times (Server-Timing) and the request's wall
// time, several builds taking their frames in turn; three.js's is the wall time of render + readPixels in the page (performance.now()).
// A .gltf with files beside it is uploaded as a zip of its folder (needs zip).
import { spawn, execFileSync } from "node:child_process";
import { createServer } from "node:http";
import { readFileSync, existsSync, statSync } from "node:fs";
import { dirname, basename, join, extname, resolve } from "node:path";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";

const here = dirname(fileURLToPath(import.meta.url));
const args = process.argv.slice(2);
const opt = { showroomd: [], levels: "off,balanced,high", frames: 8, warmup: 3, width: 1024, height: 768, threejs: "bare", query: "" };
const models = [];
for (let i = 0; i < args.length; ++i) {
  const a = args[i];
  if (a === "--showroomd") opt.showroomd.push(args[++i]);
  else if (a.startsWith("--")) opt[a.slice(2)] = args[++i];
  else models.push(resolve(a));
}
if (!opt.showroomd.length || !models.length) {
  console.error("usage: compare.mjs --showroomd PATH [--showroomd PATH2] [options] MODEL ...");
  process.exit(2);
}
const W = +opt.width, H = +opt.height, FRAMES = +opt.frames, WARMUP = +opt.warmup;
const VIEW = { dir: [0.6, 0.45, 1.0], yfov: 40 };
const median = v => { const s = [...v].sort((a, b) => a - b); return s.length % 2 ? s[(s.length - 1) / 2] : (s[s.length / 2 - 1] + s[s.length / 2]) / 2; };
const fmt = v => v.map(x => x.toFixed(0)).join(" ");

// The page, three.js and the models, from one loopback server.
const types = { ".html": "text/html", ".js": "text/javascript", ".glb": "model/gltf-binary", ".gltf": "model/gltf+json", ".png": "image/png", ".jpg": "image/jpeg", ".bin": "application/octet-stream" };
const files = createServer((req, res) => {
  const url = decodeURIComponent(req.url.split("?")[0]);
  let path = null;
  if (url === "/") path = join(here, "page.html");
  else if (url.startsWith("/three/")) path = join(here, "node_modules/three", url.slice(7));
  else if (url.startsWith("/model/")) {
    const [, , index, ...rest] = url.split("/");
    const m = models[+index];
    if (m) path = join(dirname(m), rest.join("/"));
  }
  if (!path || path.includes("..") || !existsSync(path) || !statSync(path).isFile()) { res.writeHead(404); return res.end(); }
  res.writeHead(200, { "Content-Type": types[extname(path)] || "application/octet-stream" });
  res.end(readFileSync(path));
});
await new Promise(r => files.listen(0, "127.0.0.1", r));
const filesUrl = `http://127.0.0.1:${files.address().port}`;

function startDaemon(path) {
  return new Promise((resolveStart, reject) => {
    const proc = spawn(path, ["--port", "0", "--quiet"], { stdio: ["ignore", "pipe", "inherit"] });
    let out = "";
    proc.stdout.on("data", d => {
      out += d;
      const m = out.match(/listening on (http:\/\/[\d.]+:\d+)/);
      if (m) resolveStart({ proc, url: m[1] });
    });
    proc.on("exit", code => reject(new Error(`${path} exited with ${code}`)));
  });
}

async function upload(url, model) {
  let body, type;
  if (extname(model) === ".gltf") {
    body = execFileSync("zip", ["-q", "-j", "-", ...execFileSync("ls", [dirname(model)]).toString().trim().split("\n").map(f => join(dirname(model), f))]);
    type = "application/zip";
  } else {
    body = readFileSync(model);
    type = "model/gltf-binary";
  }
  const r = await fetch(`${url}/v1/scenes`, { method: "POST", headers: { "Content-Type": type }, body });
  if (!r.ok) throw new Error(`upload of ${model}: ${r.status} ${await r.text()}`);
  return (await r.json()).id;
}

// One showroomd frame: the GPU sum of its passes, the request's wall time, and what it kept.
async function showroomFrame(url, query) {
  const t = performance.now();
  const r = await fetch(`${url}/v1/render?${query}`);
  await r.arrayBuffer();
  const wall = performance.now() - t;
  if (!r.ok) throw new Error(`render: ${r.status}`);
  let gpu = 0, cached = [];
  for (const e of (r.headers.get("server-timing") || "").split(",")) {
    const [name, ...parts] = e.trim().split(";");
    for (const p of parts) {
      if (p.startsWith("dur=") && name !== "queue") gpu += +p.slice(4);
      if (p === 'desc="cached"') cached.push(name);
    }
  }
  return { gpu, wall, cached };
}

const browser = await chromium.launch({
  executablePath: "/usr/bin/chromium",
  args: ["--headless", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist",
         "--disable-background-networking", "--disable-component-update", "--no-first-run"],
});
const daemons = [];
for (const path of opt.showroomd) daemons.push({ path, ...(await startDaemon(path)) });
const summary = [];
try {
  for (const [index, model] of models.entries()) {
    const name = basename(model, extname(model));
    console.log(`\n== ${name}`);
    let view = null;
    const three = {};
    for (const variant of opt.threejs.split(",")) {
      const page = await browser.newPage({ viewport: { width: W, height: H } });
      page.on("pageerror", e => console.error("page error:", e.message));
      await page.goto(`${filesUrl}/`);
      await page.waitForFunction(() => window.setup);
      const info = await page.evaluate(([u, w, h, v, full]) => window.setup(u, w, h, v, full),
                                       [`${filesUrl}/model/${index}/${basename(model)}`, W, H, VIEW, variant === "full"]);
      view = view || info;
      const times = [];
      for (let i = 0; i < WARMUP + FRAMES; ++i) {
        const ms = await page.evaluate(() => window.frame());
        if (i >= WARMUP) times.push(ms);
      }
      await page.close();
      three[variant] = median(times);
      console.log(`three.js ${variant} (${info.renderer}): median ${median(times).toFixed(1)} ms; frames ${fmt(times)}`);
    }
    const camera = `eye=${view.eye.join(",")}&target=${view.target.join(",")}&yfov=${view.yfov}`;
    // Every build gets the same frames in turn (A, B, A, B...), so that a machine that slows
    // down for a while slows them alike.
    const ids = [];
    for (const d of daemons) ids.push(await upload(d.url, model));
    for (const level of opt.levels.split(",")) {
      const runs = daemons.map(() => ({ gpu: [], wall: [], cached: [] }));
      for (let i = 0; i < WARMUP + FRAMES; ++i)
        for (const [k, d] of daemons.entries()) {
          const query = `scene=${ids[k]}&width=${W}&height=${H}&quality=${level}&${camera}${opt.query ? "&" + opt.query : ""}`;
          const f = await showroomFrame(d.url, query);
          if (i >= WARMUP) runs[k].gpu.push(f.gpu), runs[k].wall.push(f.wall), runs[k].cached = f.cached;
        }
      for (const [k, d] of daemons.entries()) {
        const { gpu, wall, cached } = runs[k];
        const ratio = three.bare ? ` = ${(median(gpu) / three.bare).toFixed(2)}x three.js bare` : "";
        console.log(`showroomd ${daemons.length > 1 ? d.path + " " : ""}${level}: GPU median ${median(gpu).toFixed(1)} ms${ratio}, ` +
                    `wall median ${median(wall).toFixed(1)} ms (wall - GPU ${(median(wall) - median(gpu)).toFixed(1)}); ` +
                    `GPU frames ${fmt(gpu)}; wall frames ${fmt(wall)}${cached.length ? "; cached: " + cached.join(" ") : ""}`);
        summary.push({ model: name, daemon: d.path, level, gpu: median(gpu), wall: median(wall), three });
      }
    }
  }
} finally {
  await browser.close();
  for (const d of daemons) d.proc.kill("SIGTERM");
  files.close();
}
console.log("\nmodel | build | level | GPU ms | wall ms | three.js bare ms | ratio" + (opt.threejs.includes("full") ? " | three.js full ms" : ""));
for (const s of summary)
  console.log(`${s.model} | ${s.daemon} | ${s.level} | ${s.gpu.toFixed(1)} | ${s.wall.toFixed(1)} | ${s.three.bare?.toFixed(1) ?? "-"} | ` +
              `${s.three.bare ? (s.gpu / s.three.bare).toFixed(2) + "x" : "-"}` + (s.three.full ? ` | ${s.three.full.toFixed(1)}` : ""));

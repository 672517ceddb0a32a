// The local cluster's nginx (deploy/local/nginx-conf.sh) routes as the Kubernetes Ingresses do:
// the Ingresses of `kubectl kustomize deploy/kubernetes` against the generated configuration,
// Ingress by Ingress: its paths are locations, its hash key is the upstream's consistent hash,
// and each nginx.ingress.kubernetes.io annotation is the directive ingress-nginx makes of it
// (timeouts, next-upstream and its tries, body size). Every annotation there must be one the
// generator knows. `nginx -t` accepts the file. The check is shown to fail on a changed Ingress.
//   node tests/deploy/nginx.test.mjs
import { execFileSync } from "node:child_process";
import { mkdtempSync, readFileSync, writeFileSync, rmSync, mkdirSync } from "node:fs";
import os from "node:os";
import path from "node:path";
import assert from "node:assert/strict";
import { fileURLToPath } from "node:url";
import YAML from "yaml";

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "../..");
const kubectl = process.env.KUBECTL || "kubectl";
const prefix = "nginx.ingress.kubernetes.io/";
// Annotation -> [directive, how ingress-nginx writes the value, ingress-nginx's default].
const directives = {
  "proxy-body-size": ["client_max_body_size", v => v, "1m"],
  "proxy-connect-timeout": ["proxy_connect_timeout", v => v + "s", "5s"],
  "proxy-send-timeout": ["proxy_send_timeout", v => v + "s", "60s"],
  "proxy-read-timeout": ["proxy_read_timeout", v => v + "s", "60s"],
  "proxy-next-upstream": ["proxy_next_upstream", v => v, "error timeout"],
  "proxy-next-upstream-tries": ["proxy_next_upstream_tries", v => v, "3"],
  "proxy-next-upstream-timeout": ["proxy_next_upstream_timeout", v => v + "s", "0s"],
  "proxy-request-buffering": ["proxy_request_buffering", v => v, "on"],
};
const known = new Set([...Object.keys(directives), "upstream-hash-by"]);

function generate(dir, ingressYaml) {
  return execFileSync(path.join(root, "deploy/local/nginx-conf.sh"), ["18080", dir, "18081", "18082", "18083"],
                      { encoding: "utf8", env: { ...process.env, ...(ingressYaml ? { INGRESS_YAML: ingressYaml } : {}) } });
}

// The generated file's locations ({ingress, path, exact, upstream, directives}) and upstreams ({hash, servers}).
function parse(conf) {
  const locations = [], upstreams = {};
  for (const m of conf.matchAll(/location (= )?(\S+) \{\n\s*# From the Ingress (\S+) [^\n]*\n([\s\S]*?)\n\s*\}/g)) {
    const d = {};
    for (const line of m[4].split("\n")) {
      const x = line.trim().match(/^(\w+) (.*);$/);
      if (x && !x[1].startsWith("proxy_set_header")) d[x[1]] = x[2];
    }
    locations.push({ exact: !!m[1], path: m[2], ingress: m[3], upstream: d.proxy_pass.replace("http://", ""), d });
  }
  for (const m of conf.matchAll(/upstream (\S+) \{\n([\s\S]*?)\n\s*\}/g)) {
    const hash = m[2].match(/hash (\S+) consistent;/);
    upstreams[m[1]] = { hash: hash ? hash[1] : null, servers: [...m[2].matchAll(/server (\S+)/g)].map(s => s[1]) };
  }
  return { locations, upstreams };
}

// Every way the configuration differs from the Ingresses; [] when it routes as they do.
function differences(ingresses, conf) {
  const out = [], { locations, upstreams } = parse(conf);
  for (const ing of ingresses) {
    const name = ing.metadata.name, ann = ing.metadata.annotations || {};
    for (const k of Object.keys(ann))
      if (k.startsWith(prefix) && !known.has(k.slice(prefix.length))) out.push(`${name}: ${k} is not one nginx-conf.sh knows`);
    for (const rule of ing.spec.rules)
      for (const p of rule.http.paths) {
        const loc = locations.find(l => l.ingress === name && l.path === p.path);
        if (!loc) { out.push(`${name}: no location for ${p.path}`); continue; }
        if (loc.exact !== (p.pathType === "Exact")) out.push(`${name} ${p.path}: pathType ${p.pathType}, location exact=${loc.exact}`);
        const up = upstreams[loc.upstream];
        if (!up) { out.push(`${name} ${p.path}: no upstream ${loc.upstream}`); continue; }
        const hash = ann[prefix + "upstream-hash-by"] || null;
        if (up.hash !== hash) out.push(`${name} ${p.path}: hash ${up.hash}, the Ingress ${hash}`);
        if (up.servers.length !== 3) out.push(`${name}: ${up.servers.length} servers for 3 replicas`);
        for (const [key, [directive, write, fallback]] of Object.entries(directives)) {
          const want = ann[prefix + key] !== undefined ? write(String(ann[prefix + key])) : fallback;
          if (loc.d[directive] !== want) out.push(`${name} ${p.path}: ${directive} ${loc.d[directive]}, the Ingress ${want}`);
        }
        if (loc.d.proxy_pass === undefined) out.push(`${name} ${p.path}: no proxy_pass`);
      }
  }
  // ingress-nginx passes the client's Host: showroomd's DNS-rebinding check reads it.
  if (!/proxy_set_header Host \$http_host;/.test(conf)) out.push("the client's Host is not passed");
  return out;
}

const rendered = execFileSync(kubectl, ["kustomize", path.join(root, "deploy/kubernetes")], { encoding: "utf8" });
const ingresses = YAML.parseAllDocuments(rendered).map(d => d.toJS()).filter(o => o && o.kind === "Ingress");
assert.equal(ingresses.length, 2, "the hashed Ingress and the uploads' Ingress");
assert.ok(ingresses.some(i => i.metadata.annotations[prefix + "upstream-hash-by"] === "$arg_scene"), "renders hashed by ?scene=");

const dir = mkdtempSync(path.join(os.tmpdir(), "showroom-nginx-conf-"));
try {
  const conf = generate(dir);
  assert.deepEqual(differences(ingresses, conf), [], "the generated nginx configuration routes as the Ingresses do");
  const file = path.join(dir, "nginx.conf");
  writeFileSync(file, conf);
  mkdirSync(path.join(dir, "nginx-tmp"));
  const nginx = ["/usr/sbin/nginx", "nginx"].find(n => { try { execFileSync(n, ["-v"], { stdio: "ignore" }); return true; } catch { return false; } });
  assert.ok(nginx, "nginx is installed (install-deps.sh --test)");
  execFileSync(nginx, ["-t", "-q", "-c", file, "-e", path.join(dir, "nginx-error.log")], { stdio: ["ignore", "inherit", "inherit"] });

  // The check can fail: an Ingress whose read timeout and tries changed, and an annotation the
  // generator does not know, against the configuration made from the committed file.
  const changed = structuredClone(ingresses);
  changed[0].metadata.annotations[prefix + "proxy-read-timeout"] = "7";
  changed[0].metadata.annotations[prefix + "proxy-next-upstream-tries"] = "4";
  changed[1].metadata.annotations[prefix + "limit-rps"] = "5";
  const found = differences(changed, conf);
  assert.equal(found.length, 3, "three differences found: " + JSON.stringify(found));
  // And the generator follows its input: a changed file, a changed configuration.
  const alt = path.join(dir, "ingress.yaml");
  writeFileSync(alt, readFileSync(path.join(root, "deploy/kubernetes/base/ingress.yaml"), "utf8").replace(/proxy-read-timeout: "3600"/, 'proxy-read-timeout: "7"'));
  assert.match(generate(dir, alt), /proxy_read_timeout 7s;/);
  console.log(`nginx.test: ${parse(conf).locations.length} locations match ${ingresses.length} Ingresses; nginx -t accepts the file`);
} finally {
  rmSync(dir, { recursive: true, force: true });
}

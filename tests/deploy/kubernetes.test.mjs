// deploy/kubernetes and deploy/kubernetes/gpu, rendered offline by `kubectl kustomize`, checked
// object by object against the Kubernetes API schemas (kubernetes-models: types, required
// fields, formats), then against the daemon they run: every flag of the container is one
// showroomd takes, the probes and the scrape annotations reach its /healthz and /metrics, the
// autoscaler's gauge is one it exports, the Service, volume and Ingress point at what exists. No
// cluster is needed.
//   node tests/deploy/kubernetes.test.mjs /path/to/showroomd      (KUBECTL: the kubectl to use)
import { execFileSync, spawn } from "node:child_process";
import { readFileSync } from "node:fs";
import assert from "node:assert/strict";
import { fileURLToPath } from "node:url";
import path from "node:path";
import YAML from "yaml";
import { Deployment } from "kubernetes-models/apps/v1";
import { Service, PersistentVolumeClaim } from "kubernetes-models/v1";
import { HorizontalPodAutoscaler } from "kubernetes-models/autoscaling/v2";
import { Ingress } from "kubernetes-models/networking.k8s.io/v1";

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "../..");
const daemonPath = process.argv[2] || process.env.SHOWROOMD_PATH;
assert.ok(daemonPath, "give the showroomd path as the first argument");
const kubectl = process.env.KUBECTL || "kubectl";

const models = {
  "apps/v1/Deployment": Deployment,
  "v1/Service": Service,
  "v1/PersistentVolumeClaim": PersistentVolumeClaim,
  "autoscaling/v2/HorizontalPodAutoscaler": HorizontalPodAutoscaler,
  "networking.k8s.io/v1/Ingress": Ingress,
};

function render(dir) {
  let text;
  try {
    text = execFileSync(kubectl, ["kustomize", path.join(root, dir)], { encoding: "utf8", stdio: ["ignore", "pipe", "pipe"] });
  } catch (e) {
    throw new Error(`${kubectl} kustomize ${dir} failed (install-deps.sh --test installs kubectl): ${e.stderr || e.message}`);
  }
  const objects = YAML.parseAllDocuments(text).map(d => d.toJS()).filter(Boolean);
  for (const o of objects) {
    const Model = models[`${o.apiVersion}/${o.kind}`];
    assert.ok(Model, `${dir}: ${o.apiVersion} ${o.kind} ${o.metadata?.name}: a kind this test does not know`);
    try {
      new Model(o).validate();
    } catch (e) {
      throw new Error(`${dir}: ${o.kind} ${o.metadata.name} is not valid: ${e.message}`);
    }
  }
  return objects;
}
const one = (objects, kind, name) => {
  const found = objects.filter(o => o.kind === kind && (!name || o.metadata.name === name));
  assert.equal(found.length, 1, `one ${kind}${name ? " " + name : ""}`);
  return found[0];
};

// The validator can fail: a port given as a string is refused.
{
  const bad = { apiVersion: "v1", kind: "Service", metadata: { name: "x" }, spec: { ports: [{ port: "80" }] } };
  assert.throws(() => new Service(bad).validate(), /integer/, "the schema check refuses a string port");
}

// The daemon: its flags (from --help) and, running, what /metrics exports.
const usage = execFileSync(daemonPath, ["--help"], { encoding: "utf8" });
async function scrapeMetrics() {
  const proc = spawn(daemonPath, ["--port", "0", "--quiet"], { stdio: ["ignore", "pipe", "inherit"] });
  try {
    const url = await new Promise((resolve, reject) => {
      let out = "";
      const timer = setTimeout(() => reject(new Error("showroomd did not start: " + out)), 30000);
      proc.stdout.on("data", d => {
        out += d;
        const m = out.match(/listening on (http:\/\/[\d.]+:\d+)/);
        if (m) { clearTimeout(timer); resolve(m[1]); }
      });
      proc.on("exit", code => reject(new Error("showroomd exited with " + code)));
    });
    const health = await fetch(url + "/healthz");
    assert.equal(health.status, 200);
    return await (await fetch(url + "/metrics")).text();
  } finally {
    proc.kill("SIGTERM");
  }
}
const metrics = await scrapeMetrics();

const dockerfile = readFileSync(path.join(root, "docker/Dockerfile"), "utf8");
const imageUid = Number(dockerfile.match(/useradd[^\n]*--uid (\d+)/)[1]);

function checkVariant(dir) {
  const objects = render(dir);
  const dep = one(objects, "Deployment", "showroom");
  const pod = dep.spec.template;
  const c = pod.spec.containers.find(x => x.name === "showroomd");
  assert.ok(c, "the showroomd container");

  // Every flag is one showroomd takes; --host serves the pod network; --port is the named port.
  const flags = Object.fromEntries(c.args.map(a => a.split("=")).map(([k, ...v]) => [k, v.join("=")]));
  for (const f of Object.keys(flags)) assert.ok(usage.includes(f + " ") || usage.includes(f + "\n") || usage.includes(f + "]"),
                                                 `${dir}: showroomd has no flag ${f}`);
  assert.equal(flags["--host"], "0.0.0.0");
  const http = c.ports.find(p => p.name === "http");
  assert.equal(String(http.containerPort), flags["--port"], "the named port is the daemon's");
  for (const probe of ["startupProbe", "readinessProbe", "livenessProbe"]) {
    assert.equal(c[probe].httpGet.path, "/healthz", `${probe} on /healthz`);
    assert.equal(c[probe].httpGet.port, "http");
  }
  const ann = pod.metadata.annotations;
  assert.equal(ann["prometheus.io/path"], "/metrics");
  assert.equal(ann["prometheus.io/port"], flags["--port"]);

  // Resources: requests for scheduling; the queue's memory limit below the container's.
  assert.ok(c.resources.requests.cpu && c.resources.requests.memory, "cpu and memory requests");
  const gib = s => Number(s.replace(/Gi$/, "")) * 1024;
  assert.ok(Number(flags["--max-queue-mb"]) < gib(c.resources.limits.memory), "--max-queue-mb under the memory limit");
  // The preStop sleep (endpoints catch up) and the drain both fit in the grace period.
  const preStop = c.lifecycle && c.lifecycle.preStop && c.lifecycle.preStop.exec.command;
  assert.ok(preStop && preStop[0] === "sleep" && Number(preStop[1]) > 0, "a preStop sleep before the SIGTERM");
  assert.ok(pod.spec.terminationGracePeriodSeconds > Number(preStop[1]) + Number(flags["--drain-timeout-s"]),
            "the grace period outlasts the preStop sleep and the drain");

  // Non-root, as the image's user.
  assert.equal(pod.spec.securityContext.runAsNonRoot, true);
  assert.equal(pod.spec.securityContext.runAsUser, imageUid, "the Dockerfile's uid");
  assert.equal(c.securityContext.allowPrivilegeEscalation, false);

  // The shared scene folder is a ReadWriteMany claim mounted where --scene-dir points; the
  // token file is in the mounted secret.
  const mount = p => c.volumeMounts.find(m => p === m.mountPath || p.startsWith(m.mountPath + "/"));
  const scenes = pod.spec.volumes.find(v => v.name === mount(flags["--scene-dir"]).name);
  const pvc = one(objects, "PersistentVolumeClaim", scenes.persistentVolumeClaim.claimName);
  assert.deepEqual(pvc.spec.accessModes, ["ReadWriteMany"]);
  assert.ok(pod.spec.volumes.find(v => v.name === mount(flags["--auth-token-file"]).name).secret, "tokens from a Secret");

  // The Service selects the pods and reaches the named port.
  const svc = one(objects, "Service", "showroom");
  for (const [k, v] of Object.entries(svc.spec.selector)) assert.equal(pod.metadata.labels[k], v, `the Service selects ${k}`);
  for (const [k, v] of Object.entries(dep.spec.selector.matchLabels)) assert.equal(pod.metadata.labels[k], v);
  assert.equal(svc.spec.ports[0].targetPort, "http");

  // The autoscaler scales this Deployment on a gauge the daemon exports.
  const hpa = one(objects, "HorizontalPodAutoscaler", "showroom");
  assert.deepEqual([hpa.spec.scaleTargetRef.kind, hpa.spec.scaleTargetRef.name], ["Deployment", dep.metadata.name]);
  assert.equal(hpa.spec.metrics[0].pods.metric.name, "showroom_queue_depth");
  assert.match(metrics, /^showroom_state\{what="queue_depth"\} \d/m, "the gauge the adapter rule reads");

  // Requests that name a scene hash to a replica by it; uploads (no id yet) go to any.
  const routed = one(objects, "Ingress", "showroom");
  assert.equal(routed.metadata.annotations["nginx.ingress.kubernetes.io/upstream-hash-by"], "$arg_scene");
  const uploads = one(objects, "Ingress", "showroom-uploads");
  assert.equal(uploads.metadata.annotations["nginx.ingress.kubernetes.io/upstream-hash-by"], undefined);
  assert.deepEqual([uploads.spec.rules[0].http.paths[0].path, uploads.spec.rules[0].http.paths[0].pathType], ["/v1/scenes", "Exact"]);
  for (const ing of [routed, uploads])
    for (const p of ing.spec.rules[0].http.paths) {
      assert.equal(p.backend.service.name, svc.metadata.name);
      assert.ok(svc.spec.ports.some(sp => sp.name === p.backend.service.port.name));
    }
  return { dep, c };
}

const cpu = checkVariant("deploy/kubernetes");
assert.equal(cpu.c.resources.limits["nvidia.com/gpu"], undefined, "no GPU on the CPU variant");
const gpu = checkVariant("deploy/kubernetes/gpu");
assert.equal(gpu.c.resources.limits["nvidia.com/gpu"], 1, "one GPU a replica, from the device plugin");
assert.equal(gpu.c.resources.limits.memory, cpu.c.resources.limits.memory, "the patch keeps the memory limit");
assert.deepEqual(gpu.c.args, cpu.c.args);
console.log(`ok: deploy/kubernetes and deploy/kubernetes/gpu render with ${kubectl} kustomize and pass the schema and daemon checks`);

// The cage studio's page: no libraries, one canvas. Workspace units, y up; see docs/studio.md.
"use strict";
(() => {
const STAGES = ["candidates", "screen", "verify", "refine", "robustness", "hold"];
const $ = (id) => document.getElementById(id);
const canvas = $("canvas"), ctx = canvas.getContext("2d");
const S = {
  sid: null, config: null, object: null, document: null, formation: [], selected: -1,
  parentCandidate: null, heat: null, truth: null, label: null, net: null,
  latency: [], moveSeq: 0, netBusy: false, netQueued: false, planTimer: null,
};
window.studio = S;

// --- geometry -------------------------------------------------------------------------------
const half = () => S.config.workspace_half;
const scale = () => canvas.width / (2 * half());
const toCanvas = (x, y) => [(x + half()) * scale(), (half() - y) * scale()];
const toWorld = (px, py) => [px / scale() - half(), half() - py / scale()];
function kindOf(name) { return S.config.kinds.find((k) => k.name === name); }
function toolDisks(t) {  // as cagelearn.tools.ToolKind.disks
  const k = kindOf(t.kind), out = [];
  for (let i = 0; i < k.n_disks; i++) {
    const o = (i - (k.n_disks - 1) / 2) * k.pitch;
    out.push([t.x + Math.cos(t.theta) * o, t.y + Math.sin(t.theta) * o, k.diameter / 2]);
  }
  return out;
}
function formationBody() {
  return { tool_kinds: S.formation.map((t) => t.kind),
           tool_poses: S.formation.map((t) => [t.x, t.y, t.theta]) };
}
S.pagePoint = (x, y) => {  // for tests: a workspace point in page pixels
  const r = canvas.getBoundingClientRect(), [cx, cy] = toCanvas(x, y);
  return [r.left + cx * r.width / canvas.width, r.top + cy * r.height / canvas.height];
};
S.toolCanvasCenter = (i) => S.pagePoint(S.formation[i].x, S.formation[i].y);

// --- server ---------------------------------------------------------------------------------
async function api(path, opts = {}) {
  const url = path.startsWith("/api/") ? path : `/api/sessions/${S.sid}${path}`;
  const res = await fetch(url, opts);
  let body = null;
  try { body = await res.json(); } catch (e) { body = { error: `HTTP ${res.status}` }; }
  if (!res.ok) throw new Error(body && body.error ? body.error : `HTTP ${res.status}`);
  return body;
}
const post = (path, body) => api(path, { method: "POST", headers: { "Content-Type": "application/json" },
                                         body: JSON.stringify(body || {}) });
function say(text, info = false) {
  const m = $("message");
  m.hidden = !text; m.textContent = text || ""; m.className = info ? "info" : "";
}

// --- drawing --------------------------------------------------------------------------------
function disk(c, x, y, r, fill, stroke) {
  c.beginPath(); c.arc(x, y, r, 0, 2 * Math.PI);
  if (fill) { c.fillStyle = fill; c.fill(); }
  if (stroke) { c.strokeStyle = stroke; c.lineWidth = 1.5; c.stroke(); }
}
function heatColour(p) {  // white (0) to dark blue (1)
  const a = Math.max(0, Math.min(1, p));
  return [Math.round(255 - 215 * a), Math.round(255 - 165 * a), Math.round(255 - 55 * a)];
}
function drawHeat() {
  const h = S.heat; if (!h) return;
  const n = h.size, img = ctx.createImageData(n, n), valid = new Map();
  h.idx.forEach((k, j) => valid.set(k, h.p_cage[j]));
  for (let k = 0; k < n * n; k++) {  // full blue at the pipeline's threshold and above
    const p = valid.get(k), c = p === undefined ? [200, 200, 200] : heatColour(p / h.threshold);
    img.data.set([...c, 255], 4 * k);
  }
  const off = document.createElement("canvas"); off.width = n; off.height = n;
  off.getContext("2d").putImageData(img, 0, 0);
  ctx.imageSmoothingEnabled = false;
  const cell = h.xs[1] - h.xs[0], [x0, y0] = toCanvas(h.xs[0] - cell / 2, h.ys[0] + cell / 2);
  const px = cell * scale(), w = n * px;
  ctx.globalAlpha = 0.85; ctx.drawImage(off, x0, y0, w, w); ctx.globalAlpha = 1;
  outline(new Set(h.region), n, x0, y0, px, "#000", [4, 3]);  // the predicted region, dashed
  if (S.truth && S.truth.in_cage.length)  // the labeller's region, outlined where known
    outline(new Set(S.truth.in_cage), n, x0, y0, px, "#d00", []);
  const best = S.truth && S.truth.verified && S.truth.verified.best;
  if (best !== null && best !== undefined) {  // the verified best placement: a red star
    const [sx, sy] = toCanvas(h.xs[best % n], h.ys[Math.floor(best / n)]);
    star(sx, sy, Math.max(6, px), "#d00");
  }
}
function star(x, y, r, fill) {  // a five-pointed star of outer radius r (canvas pixels)
  ctx.beginPath();
  for (let i = 0; i < 10; i++) {
    const a = -Math.PI / 2 + i * Math.PI / 5, q = i % 2 ? r * 0.45 : r;
    ctx.lineTo(x + q * Math.cos(a), y + q * Math.sin(a));
  }
  ctx.closePath(); ctx.fillStyle = fill; ctx.fill(); ctx.strokeStyle = "#fff"; ctx.lineWidth = 1; ctx.stroke();
}
function outline(inside, n, x0, y0, px, colour, dash) {  // the border of a set of grid cells
  ctx.strokeStyle = colour; ctx.lineWidth = 2; ctx.setLineDash(dash); ctx.beginPath();
  for (const k of inside) {
    const r = Math.floor(k / n), c = k % n, x = x0 + c * px, y = y0 + r * px;
    if (r === 0 || !inside.has(k - n)) { ctx.moveTo(x, y); ctx.lineTo(x + px, y); }
    if (r === n - 1 || !inside.has(k + n)) { ctx.moveTo(x, y + px); ctx.lineTo(x + px, y + px); }
    if (c === 0 || !inside.has(k - 1)) { ctx.moveTo(x, y); ctx.lineTo(x, y + px); }
    if (c === n - 1 || !inside.has(k + 1)) { ctx.moveTo(x + px, y); ctx.lineTo(x + px, y + px); }
  }
  ctx.stroke(); ctx.setLineDash([]);
}
function draw() {
  ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, canvas.width, canvas.height);
  if (!S.config) return;
  drawHeat();
  const s = scale();
  if (S.object) for (const [x, y, r] of S.object.disks) {
    const [cx, cy] = toCanvas(x, y); disk(ctx, cx, cy, r * s, "rgba(60,60,60,0.75)");
  }
  S.formation.forEach((t, i) => {
    const sel = i === S.selected;
    for (const [x, y, r] of toolDisks(t)) {
      const [cx, cy] = toCanvas(x, y);
      disk(ctx, cx, cy, r * s, sel ? "rgba(240,140,0,0.85)" : "rgba(30,150,60,0.85)", "#063");
    }
  });
  ctx.fillStyle = "#000"; ctx.font = "13px sans-serif";
  const lines = [];
  if (S.label) lines.push(`labeller: ${S.label.in_cage ? "in C_cage" : "not in C_cage"}, Q_cl ${S.label.q_cl.toFixed(2)}, eps_col ${S.label.eps_col.toFixed(2)}`);
  if (S.net) lines.push(`networks: p_cage ${S.net.p_cage.toFixed(3)}, Q_cl ${S.net.q_cl.toFixed(2)}`);
  lines.forEach((l, j) => ctx.fillText(l, 8, 18 + 16 * j));
}
function thumbnail(entry, size = 110) {
  const c = document.createElement("canvas"); c.width = size; c.height = size;
  const g = c.getContext("2d"), all = S.object.disks.concat(entry.tool_disks);
  let lo = Infinity, hi = -Infinity;
  for (const [x, y, r] of all) { lo = Math.min(lo, x - r, y - r); hi = Math.max(hi, x + r, y + r); }
  const k = size / (hi - lo + 2), f = (x, y) => [(x - lo + 1) * k, (hi + 1 - y) * k];
  for (const [x, y, r] of S.object.disks) { const [a, b] = f(x, y); disk(g, a, b, r * k, "#555"); }
  for (const [x, y, r] of entry.tool_disks) { const [a, b] = f(x, y); disk(g, a, b, r * k, "#1a6"); }
  return c;
}

// --- figures ------------------------------------------------------------------------------
function showLabel(l) {
  $("label-incage").textContent = l ? (l.in_cage ? (l.complete_cage ? "yes (complete)" : "yes") : "no") : "–";
  $("label-qcl").textContent = l ? l.q_cl.toFixed(3) : "–";
  $("label-eps").textContent = l ? l.eps_col.toFixed(3) : "–";
  $("label-collision").textContent = l ? (l.collision ? "yes" : "no") : "–";
  markDisagreement();
}
function showNet(n) {
  $("net-pcage").textContent = n ? n.p_cage.toFixed(3) : "–";
  $("net-qcl").textContent = n ? n.q_cl.toFixed(3) : "–";
  $("net-caged").textContent = n ? (n.caged ? `yes (p_cage ≥ ${n.threshold.toFixed(2)})`
                                            : `no (p_cage < ${n.threshold.toFixed(2)})`) : "–";
  markDisagreement();
}
function markDisagreement() {
  const bad = S.label && S.net && S.label.in_cage !== S.net.caged;
  $("net-caged").classList.toggle("disagree", !!bad);
}
async function scoreNetwork(seq, t0) {
  if (!S.config.networks || !S.formation.length) return;
  const n = await post("/score/network", formationBody());
  if (seq !== S.moveSeq) return;
  S.net = n; showNet(n); draw();
  if (t0 !== undefined) {
    const ms = performance.now() - t0;
    $("net-ms").textContent = `${ms.toFixed(0)} ms (server ${(1000 * n.seconds).toFixed(1)})`;
    S.latency.push({ what: "network", ms, server_ms: 1000 * n.seconds });
  }
}
async function scoreLabel(seq, t0) {
  if (!S.formation.length) return;
  const l = await post("/score/label", formationBody());
  if (seq !== S.moveSeq) return;
  S.label = l; showLabel(l); draw();
  const ms = performance.now() - t0;
  $("label-ms").textContent = `${ms.toFixed(0)} ms (server ${(1000 * l.seconds).toFixed(1)})`;
  S.latency.push({ what: "label", ms, server_ms: 1000 * l.seconds, in_cage: l.in_cage });
}
function moved() {  // the end of a move: both figures, timed from now
  const seq = ++S.moveSeq, t0 = performance.now();
  S.heat = null; S.truth = null; $("heatmap-status").textContent = "";
  if (!S.formation.length) { S.label = S.net = null; showLabel(null); showNet(null); draw(); return; }
  scoreNetwork(seq, t0).catch((e) => say(e.message));
  scoreLabel(seq, t0).catch((e) => say(e.message));
}
function liveNetwork() {  // while dragging: one network request in flight at a time
  if (!S.config.networks) return;
  if (S.netBusy) { S.netQueued = true; return; }
  S.netBusy = true;
  const seq = S.moveSeq;
  post("/score/network", formationBody()).then((n) => {
    if (seq === S.moveSeq) { S.net = n; showNet(n); }
  }).catch(() => {}).finally(() => {
    S.netBusy = false;
    if (S.netQueued) { S.netQueued = false; liveNetwork(); }
  });
}
function buttons() {
  const has = !!S.object, sel = S.selected >= 0;
  $("plan-button").disabled = !has || (S.planTimer !== null);
  $("add-tool").disabled = !has || S.formation.length >= S.config.max_tools;
  for (const id of ["remove-tool", "rotate-left", "rotate-right"]) $(id).disabled = !sel;
  $("heatmap-button").disabled = !sel || !S.config.networks;
  $("export-json").disabled = !has; $("export-png").disabled = !has;
}

// --- objects and proposals ------------------------------------------------------------------
function setObject(o) {
  S.object = o; S.document = o.document; S.formation = []; S.selected = -1; S.heat = null;
  S.label = S.net = null; showLabel(null); showNet(null);
  $("object-info").textContent = `${o.name} · ${o.kind} · ${o.n_disks} disks · a_e ${o.a_e.toFixed(4)}`;
  $("plan-status").textContent = ""; $("plan-progress").value = 0; $("export-note").textContent = "";
  showDocument();
  if (S.document && S.document.proposals.length) pick(S.document.proposals[0]);
  buttons(); draw();
}
function describe(e) {
  const c = e.certificate, r = e.robustness, h = e.hold_rate, p = e.provenance;
  let t = c ? `Q_cl ${c.q_cl.toFixed(2)} · eps_col ${c.eps_col.toFixed(2)}` +
              (c.complete_cage ? " · complete cage" : "") : "no certificate";
  if (r) t += `<br>robust: ${r.n_in_cage}/${r.n_poses} poses` +
              (r.worst_q_cl !== null ? `, worst Q_cl ${r.worst_q_cl.toFixed(2)}` : "");
  if (h) t += `<br>holds ${h.held}/${h.trials} shakes ` +
              `<span class="badge ${e.weak ? "weak" : "ok"}">${e.weak ? "weak" : "holds"}</span>`;
  else if (e.verified) t += "<br>hold rate: not shaken";
  t += `<br>from: ${p.kind}${p.source_object ? " " + p.source_object : ""}` +
       (p.parent !== undefined ? ` (parent ${p.parent})` : "");
  return t;
}
function showDocument() {
  const box = $("proposals"), unv = $("unverified");
  box.innerHTML = ""; unv.innerHTML = "";
  const d = S.document;
  if (!d) { box.innerHTML = '<span class="small">none yet</span>'; return; }
  if (!d.proposals.length) box.innerHTML = `<span class="small">no verified cage: ${d.reason || ""}</span>`;
  else if (d.reason) box.insertAdjacentHTML("beforeend", `<div class="small">${d.reason}</div>`);
  for (const e of d.proposals) {
    const div = document.createElement("div");
    div.className = "proposal"; div.dataset.rank = e.rank;
    div.appendChild(thumbnail(e));
    div.insertAdjacentHTML("beforeend", `<div class="text"><b>#${e.rank}</b> ` +
      `<span class="badge ok">verified</span><br>${describe(e)}</div>`);
    div.onclick = () => pick(e);
    box.appendChild(div);
  }
  if (d.unverified.length) {
    unv.insertAdjacentHTML("beforeend", '<div class="small">unverified candidates (not shown to be cages):</div>');
    for (const e of d.unverified) {
      const div = document.createElement("div");
      div.className = "proposal unverified";
      div.appendChild(thumbnail(e, 70));
      div.insertAdjacentHTML("beforeend", `<div class="text"><span class="badge no">unverified</span><br>${describe(e)}</div>`);
      div.onclick = () => pick(e);
      unv.appendChild(div);
    }
  }
}
function pick(e) {
  S.formation = e.tool_kinds.map((k, i) => ({ kind: k, x: e.tool_poses[i][0], y: e.tool_poses[i][1],
                                             theta: e.tool_poses[i][2] }));
  S.parentCandidate = e.candidate >= 0 ? e.candidate : null;
  S.selected = S.formation.length - 1;
  for (const div of document.querySelectorAll(".proposal"))
    div.classList.toggle("selected", div.dataset.rank !== undefined && +div.dataset.rank === e.rank && e.verified);
  buttons(); moved();
}
async function uploadFile(file) {
  say("reading " + file.name + " …", true);
  if (file.size > S.config.max_upload_bytes) {
    say(`${file.name} is too large: ${file.size.toLocaleString()} bytes; the limit is ${S.config.max_upload_bytes.toLocaleString()}`);
    return;
  }
  try {
    const o = await api(`/upload?name=${encodeURIComponent(file.name)}`, { method: "POST", body: file });
    say(""); setObject(o);
  } catch (e) { say(e.message); }
}

// --- planning -------------------------------------------------------------------------------
async function plan() {
  const budget = {};
  for (const f of ["n_samples", "n_formations", "refine_rounds", "robust_rounds", "extra_sample_rounds"])
    budget[f] = parseInt($("b-" + f).value, 10);
  const limit = $("time-limit").value;
  const body = { budget, hold_trials: parseInt($("hold-trials").value, 10),
                 time_limit_s: limit ? parseFloat(limit) : null, seed: parseInt($("seed").value, 10) };
  try { await post("/plan", body); } catch (e) { say(e.message); return; }
  say(""); const t0 = performance.now();
  S.planTimer = setInterval(() => pollPlan(t0), 250); buttons();
}
async function pollPlan(t0) {
  let s;
  try { s = await api("/plan"); } catch (e) { stopPolling(); say(e.message); return; }
  const k = s.stage ? STAGES.indexOf(s.stage) : -1;
  $("plan-progress").value = s.state === "done" ? STAGES.length : Math.max(0, k);
  $("plan-status").textContent = s.state === "running"
    ? `${s.stage || "starting"} · ${s.elapsed.toFixed(1)} s` : `${s.state} in ${s.elapsed.toFixed(1)} s`;
  if (s.state === "running") return;
  stopPolling();
  S.planSeconds = (performance.now() - t0) / 1000;
  if (s.state === "failed") { say("planning failed: " + s.error); return; }
  S.document = s.document; showDocument();
  if (S.document.proposals.length) pick(S.document.proposals[0]);
  else say("no verified cage: " + (S.document.reason || ""), true);
}
function stopPolling() { clearInterval(S.planTimer); S.planTimer = null; buttons(); }

// --- heatmap --------------------------------------------------------------------------------
async function heatmap() {
  const seq = S.moveSeq;
  $("heatmap-status").textContent = "networks …";
  try {
    const h = await post("/heatmap", { formation: formationBody(), moved: S.selected });
    if (seq !== S.moveSeq) return;
    S.heat = h; S.truth = null; draw();
    $("heatmap-status").textContent = `${heatStatus(h)}; labeller's region (red) …`;
    pollTruth(h.id, seq);
  } catch (e) { $("heatmap-status").textContent = ""; say(e.message); }
}
function heatStatus(h) {  // what the networks' heatmap shows, for the status line
  return `networks: ${h.total} placements in ${(1000 * h.network_seconds).toFixed(0)} ms (blue: p_cage, full at the threshold ${h.threshold.toFixed(2)}; grey: collision; dashed: predicted region, ${h.region.length} placements, expected IoU ${h.expected_iou.toFixed(2)}${h.weak ? ", weak" : ""})`;
}
function verifiedStatus(v) {  // the verified region, certified by the labeller (none yet: "")
  if (!v) return "verifying the predicted region … · ";
  const r = v.best_robustness;
  const best = v.best === null ? "no placement in C_cage" : `best placement (red star) Q_cl ${v.best_q_cl.toFixed(2)}, robust: ${r.n_in_cage}/${r.n_poses} poses${r.n_in_cage < r.n_poses ? " (weak)" : ""}`;
  return `verified region: ${v.certified.length} placements certified in ${v.labels} labels, ${v.seconds.toFixed(1)} s (${v.closed ? "closed" : "open"}); ${best} · `;
}
async function pollTruth(id, seq) {
  if (seq !== S.moveSeq || !S.heat || S.heat.id !== id) return;
  let t;
  try { t = await api(`/heatmap/${id}/truth`); } catch (e) { return; }
  if (seq !== S.moveSeq) return;
  S.truth = t; draw();
  $("heatmap-status").textContent = `${heatStatus(S.heat)} · ${verifiedStatus(t.verified)}labeller (red outline): ${t.labelled}/${t.total} placements` + (t.done ? `, ${t.in_cage.length} in C_cage, ${t.seconds.toFixed(1)} s` + (t.iou === null ? "" : `; predicted region's IoU ${t.iou.toFixed(2)}`) : " …");
  if (!t.done) setTimeout(() => pollTruth(id, seq), 300);
}

// --- export ---------------------------------------------------------------------------------
function download(blob, name) {
  const a = document.createElement("a"); a.href = URL.createObjectURL(blob); a.download = name;
  document.body.appendChild(a); a.click(); a.remove(); setTimeout(() => URL.revokeObjectURL(a.href), 5000);
}
async function exportJson() {
  try {
    const r = await post("/export", { formation: S.formation.length ? formationBody() : null,
                                      parent_candidate: S.parentCandidate });
    S.lastExport = r.document;
    $("export-note").textContent = (r.note || "") + ` · saved as ${r.file} in the run folder`;
    download(new Blob([JSON.stringify(r.document, null, 2)], { type: "application/json" }), "proposals.json");
  } catch (e) { say(e.message); }
}
function exportPng() { canvas.toBlob((b) => download(b, "studio-view.png"), "image/png"); }

// --- interaction ----------------------------------------------------------------------------
let drag = null;
function hit(px, py) {
  const [x, y] = toWorld(px, py);
  for (let i = S.formation.length - 1; i >= 0; i--)
    for (const [cx, cy, r] of toolDisks(S.formation[i]))
      if (Math.hypot(x - cx, y - cy) <= r + 0.5) return i;
  return -1;
}
function canvasXY(ev) {
  const r = canvas.getBoundingClientRect();
  return [(ev.clientX - r.left) * canvas.width / r.width, (ev.clientY - r.top) * canvas.height / r.height];
}
canvas.addEventListener("mousedown", (ev) => {
  const [px, py] = canvasXY(ev), i = hit(px, py);
  S.selected = i; buttons(); draw();
  if (i < 0) return;
  const [x, y] = toWorld(px, py);
  drag = { i, dx: S.formation[i].x - x, dy: S.formation[i].y - y, moved: false };
  S.moveSeq++; canvas.style.cursor = "grabbing";
});
window.addEventListener("mousemove", (ev) => {
  if (!drag) return;
  const [px, py] = canvasXY(ev), [x, y] = toWorld(px, py), t = S.formation[drag.i];
  t.x = Math.max(-half(), Math.min(half(), x + drag.dx)); t.y = Math.max(-half(), Math.min(half(), y + drag.dy));
  drag.moved = true; S.heat = null; draw(); liveNetwork();
});
window.addEventListener("mouseup", () => {
  if (!drag) return;
  const was = drag; drag = null; canvas.style.cursor = "grab";
  if (was.moved) moved();
});
let wheelTimer = null;
function rotate(deg) {
  if (S.selected < 0) return;
  S.formation[S.selected].theta += deg * Math.PI / 180; S.heat = null; draw();
  clearTimeout(wheelTimer); wheelTimer = setTimeout(moved, 120);
}
canvas.addEventListener("wheel", (ev) => { if (S.selected >= 0) { ev.preventDefault(); rotate(ev.deltaY > 0 ? 5 : -5); } });
canvas.addEventListener("keydown", (ev) => {
  if (ev.key === "q") rotate(5); else if (ev.key === "e") rotate(-5);
  else if (ev.key === "Delete" || ev.key === "Backspace") removeTool();
});
function removeTool() {
  if (S.selected < 0) return;
  S.formation.splice(S.selected, 1); S.selected = S.formation.length - 1; buttons(); moved();
}
function addTool() {
  const kind = $("kind-select").value, h = half() - 5;
  const spots = [[0, h], [h, 0], [0, -h], [-h, 0]];
  const free = spots.find(([x, y]) => !S.formation.some((t) => Math.hypot(t.x - x, t.y - y) < 3)) || spots[0];
  S.formation.push({ kind, x: free[0], y: free[1], theta: 0 });
  S.selected = S.formation.length - 1; buttons(); moved();
}

async function start() {
  const t0 = performance.now();
  S.config = await api("/api/config");
  S.sid = (await api("/api/sessions", { method: "POST" })).id;
  const shipped = $("shipped-select");
  for (const split of ["train", "val", "test"]) {
    const g = document.createElement("optgroup"); g.label = `${S.config.dataset} · ${split}`;
    for (const o of S.config.shipped.filter((o) => o.split === split))
      g.insertAdjacentHTML("beforeend", `<option value="${o.index}">${o.id} (${o.family})</option>`);
    shipped.appendChild(g);
  }
  for (const n of S.config.named) $("named-select").insertAdjacentHTML("beforeend", `<option>${n}</option>`);
  for (const k of S.config.kinds) $("kind-select").insertAdjacentHTML("beforeend", `<option>${k.name}</option>`);
  $("file-input").onchange = (ev) => { if (ev.target.files[0]) uploadFile(ev.target.files[0]); ev.target.value = ""; };
  $("load-picked").onclick = async () => {
    const named = $("named-select").value, idx = shipped.value;
    const body = named ? { named } : idx ? { shipped: parseInt(idx, 10) } : null;
    if (!body) { say("pick a shipped object or a named shape first"); return; }
    try { say(""); setObject(await post("/object", body)); } catch (e) { say(e.message); }
  };
  $("plan-button").onclick = plan;
  $("add-tool").onclick = addTool; $("remove-tool").onclick = removeTool;
  $("rotate-left").onclick = () => rotate(5); $("rotate-right").onclick = () => rotate(-5);
  $("heatmap-button").onclick = heatmap;
  $("export-json").onclick = exportJson; $("export-png").onclick = exportPng;
  buttons(); draw();
  S.readyMs = performance.now() - t0; S.readyAt = performance.now();  // since navigation start
  document.body.dataset.ready = "1";
}
start().catch((e) => say("the studio could not start: " + e.message));
})();

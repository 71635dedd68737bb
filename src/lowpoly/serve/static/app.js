// lowpoly web app: the page talks to the JSON API of lowpoly.serve.app and draws meshes as SVG.
// No framework and no network beyond this server.
"use strict";

const $ = (id) => document.getElementById(id);
const S = {
  info: null,
  photo: null,        // {photo, name, width, height}
  rankJob: null,      // thinning ranking job id
  maxFaces: 5000,
  resultJob: null,    // job whose mesh is shown (rank or stylize)
  running: null,      // stylize job id while it runs
  source: null,       // EventSource of the running job
  want: null,         // latest slider request {t0}
  inflight: false,
  redraws: [],        // {faces, total_ms, fetch_ms, server_ms, draw_ms}
  painting: false,
  brushDirty: false,
  rankSeq: 0,
  planJob: null,      // the latest color plan job shown as the overlay
  plans: 0,           // color plans made for this photo (the browser test waits on it)
  subjectDirty: false,
  planSeq: 0,
};
window.lowpoly = S;

// -- errors and status -----------------------------------------------------------------------------------
function showError(msg) {
  const e = $("error");
  e.textContent = msg;
  e.hidden = false;
}
function clearError() { $("error").hidden = true; $("error").textContent = ""; }
function status(msg) { $("status").textContent = msg; }

async function api(url, opts = {}) {
  let res;
  try {
    res = await fetch(url, opts);
  } catch (err) {
    throw new Error("the server did not answer (is lowpoly serve still running?)");
  }
  const type = res.headers.get("content-type") || "";
  if (!res.ok) {
    let msg = `the server answered ${res.status}`;
    if (type.includes("json")) {
      try { msg = (await res.json()).error || msg; } catch (_) { /* keep the status line */ }
    }
    throw new Error(msg);
  }
  return type.includes("json") ? res.json() : res.blob();
}

function guarded(fn) {
  return async (...args) => {
    try { await fn(...args); } catch (err) { showError(err.message); status("Something went wrong; see the message above."); }
  };
}

// -- setup ---------------------------------------------------------------------------------------------------
async function init() {
  S.info = await api("/api/info");
  for (const name of S.info.examples) $("example").add(new Option(name, name));
  for (const m of S.info.methods) $("method").add(new Option(m.name, m.name));
  $("method").value = "thinning";
  for (const k of S.info.kinds) $("kind").add(new Option(k, k));
  const pal = $("palette");
  pal.add(new Option("photo colors (no palette)", ""));
  for (const name of Object.keys(S.info.palettes)) pal.add(new Option(name, name));
  pal.add(new Option("auto: K colors from the photo", "auto"));
  pal.add(new Option("my colors (hex list or file)", "custom"));
  const list = $("palette-list");
  for (const [name, hexes] of Object.entries(S.info.palettes)) {
    const row = document.createElement("div");
    row.className = "pal";
    row.dataset.name = name;
    row.innerHTML = `<b>${name}</b>` + hexes.map((h) => `<span style="background:${h}" title="${h}"></span>`).join("");
    row.onclick = () => { pal.value = name; paletteChanged(); };
    list.appendChild(row);
  }
  methodChanged();
  paletteChanged();
}

function paletteSpec() {
  const v = $("palette").value;
  if (v === "auto") return `auto:${$("palette-k").value}`;
  if (v === "custom") return $("palette-hex").value.trim() || null;
  return v || null;
}

function showSwatches(hexes) {
  S.shownPalette = null;
  $("swatches").innerHTML = (hexes || []).map((h) => `<span style="background:${h}" title="${h}"></span>`).join("");
}

function paletteChanged() {
  const v = $("palette").value;
  $("palette-auto").hidden = v !== "auto";
  $("palette-custom").hidden = v !== "custom";
  if (S.info.palettes[v]) showSwatches(S.info.palettes[v]);
  else if (v === "custom") showSwatches($("palette-hex").value.split(/[\s,]+/).filter((h) => /^#?[0-9a-f]{3,6}$/i.test(h)).map((h) => (h[0] === "#" ? h : "#" + h)));
  else showSwatches([]);
  liveRedraw();
}

function methodChanged() {
  const name = $("method").value;
  const m = S.info.methods.find((x) => x.name === name);
  $("method-summary").textContent = m.summary;
  const thinning = name === "thinning";
  $("thinning-panel").hidden = !thinning;
  $("job-panel").hidden = thinning;
  $("brush").hidden = !thinning;  // the detail brush shapes the thinning ranking only
  // the thinning slider's live mesh takes argmax/softmax/mean; colors "plan" is for the methods run as jobs
  $("colors-plan").disabled = thinning;
  if (thinning && $("colors").value === "plan") $("colors").value = "";
  if (!thinning) setSubjectPainting(true);  // no detail brush here: the photo takes the subject brush
  const box = $("options");
  box.innerHTML = "";
  if (!thinning) {
    for (const o of m.options) {
      const label = document.createElement("label");
      label.title = o.help;
      let input;
      if (o.kind === "bool") {
        input = document.createElement("input");
        input.type = "checkbox";
        input.checked = !!o.default;
      } else if (o.kind === "choice") {
        input = document.createElement("select");
        for (const c of o.choices) input.add(new Option(c, c));
        input.value = o.default;
      } else {
        input = document.createElement("input");
        input.type = "number";
        input.step = o.kind === "int" ? "1" : "any";
        if (o.default !== null) input.value = o.default;
      }
      input.dataset.dest = o.dest;
      input.dataset.default = String(!!o.default);
      input.dataset.value = o.default === null ? "" : String(o.default);
      input.dataset.kind = o.kind;
      input.id = "opt-" + o.dest;
      // a switch that is on by default (--no-plan) is shown by what it turns on: "plan", ticked
      const name = o.kind === "bool" && o.default ? o.dest.replace(/_/g, "-") : o.flag.replace(/^--/, "");
      label.append(`${name} `, input);
      box.appendChild(label);
    }
  }
  if (S.photo && thinning && !S.rankJob) startRank();
}

function methodOptions() {
  const out = {};
  for (const input of $("options").querySelectorAll("[data-dest]")) {
    const k = input.dataset.kind;
    // a switch is sent only when moved off its default, as the CLI's flags are (e.g. --no-plan)
    if (k === "bool") { if (input.checked !== (input.dataset.default === "true")) out[input.dataset.dest] = input.checked; }
    else if (k === "choice") { if (input.value !== input.dataset.value) out[input.dataset.dest] = input.value; }
    else if (input.value !== "" && input.value !== input.dataset.value) out[input.dataset.dest] = Number(input.value);
  }
  return out;
}

// -- photo ---------------------------------------------------------------------------------------------------
async function upload(form) {
  clearError();
  status("Uploading…");
  const p = await api("/api/photos", { method: "POST", body: form });
  S.photo = p;
  S.rankJob = null;
  S.resultJob = null;
  setDownloads(false);
  $("result").innerHTML = "";
  $("face-count").textContent = "";
  const img = $("photo");
  img.src = `/api/photos/${p.photo}/image.png`;
  for (const c of [$("brush"), $("subject-brush")]) {
    c.width = p.width;
    c.height = p.height;
  }
  S.brushDirty = S.subjectDirty = false;
  S.planJob = null;
  S.plans = 0;
  $("plan-overlay").hidden = true;
  $("plan-overlay").removeAttribute("src");
  status(`${p.name}: ${p.width} × ${p.height} px`);
  if ($("method").value === "thinning") await startRank();
}

function uploadFile(file) {
  if (!file) return;
  const limit = S.info.limits.max_upload_mb * 1024 * 1024;
  if (file.size > limit) {
    showError(`the file is ${(file.size / 1048576).toFixed(1)} MB; the limit is ${S.info.limits.max_upload_mb} MB`);
    return;
  }
  const form = new FormData();
  form.append("file", file, file.name);
  return upload(form);
}

// -- jobs ----------------------------------------------------------------------------------------------------
function describe(st) {
  if (st.state === "queued") return st.position ? `queued: position ${st.position}` : "queued";
  if (st.state === "running") return "running";
  if (st.state === "failed") return `failed: ${st.error}`;
  return st.state;
}

function watch(jobId, onProgress) {
  return new Promise((resolve) => {
    const src = new EventSource(`/api/jobs/${jobId}/events`);
    S.source = src;
    src.addEventListener("progress", (ev) => onProgress && onProgress(JSON.parse(ev.data)));
    src.addEventListener("state", (ev) => {
      const st = JSON.parse(ev.data);
      $("job-state").textContent = describe(st);
      if (["done", "failed", "cancelled"].includes(st.state)) { src.close(); resolve(st); }
    });
    src.onerror = () => {
      if (src.readyState === EventSource.CLOSED) return;
      src.close();
      api(`/api/jobs/${jobId}`).then(resolve, () => resolve({ state: "failed", error: "lost contact with the server" }));
    };
  });
}

// -- thinning: rank once, then a mesh per slider position ------------------------------------------------------
async function startRank() {
  if (!S.photo) return;
  const seq = ++S.rankSeq;
  const form = new FormData();
  form.append("superpixels", $("superpixels").value);
  if (S.brushDirty) form.append("weights", await weightMap(), "weights.png");
  status("Ranking the candidate vertices…");
  const job = await api(`/api/photos/${S.photo.photo}/rank`, { method: "POST", body: form });
  const st = await watch(job.job);
  if (seq !== S.rankSeq) return;  // a newer ranking was asked for meanwhile
  if (st.state !== "done") throw new Error(st.error || `the ranking was ${st.state}`);
  S.rankJob = job.job;
  S.resultJob = job.job;
  S.maxFaces = Math.min(st.max_faces, S.info.limits.max_faces);
  $("faces").max = S.maxFaces;
  status(`Ranked ${st.candidates} candidates in ${st.seconds} s: any face count up to ${S.maxFaces} is instant.`);
  setDownloads(true);
  liveRedraw();
}

function meshQuery() {
  const q = new URLSearchParams({ faces: $("faces").value, contrast: $("contrast").value });
  const pal = paletteSpec();
  if (pal) q.set("palette", pal);
  if ($("colors").value) q.set("colors", $("colors").value);
  return q;
}

function liveRedraw() {
  if (!S.rankJob || $("method").value !== "thinning") return;
  S.want = { t0: performance.now(), faces: Number($("faces").value) };
  if (!S.inflight) pump();
}

function afterPaint() {
  // the rAF callback runs just before the frame is painted; a message posted there is handled after it
  return new Promise((resolve) => requestAnimationFrame(() => {
    const ch = new MessageChannel();
    ch.port1.onmessage = () => resolve();
    ch.port2.postMessage(0);
  }));
}

async function pump() {
  S.inflight = true;
  try {
    while (S.want) {
      const w = S.want;
      S.want = null;
      const tf = performance.now();
      let m;
      try {
        m = await api(`/api/jobs/${S.rankJob}/mesh?${meshQuery()}`);
      } catch (err) { showError(err.message); continue; }
      clearError();
      const td = performance.now();
      drawMesh(m);
      await afterPaint();
      const t1 = performance.now();
      const r = { faces: m.faces, asked: w.faces, total_ms: t1 - w.t0, fetch_ms: td - tf, server_ms: m.server_ms, draw_ms: t1 - td };
      S.redraws.push(r);
      $("timing").textContent = `· ${r.total_ms.toFixed(0)} ms`;
    }
  } finally { S.inflight = false; }
}

// -- drawing -------------------------------------------------------------------------------------------------
function drawMesh(m) {
  // one <path> per color, each face a closed triangle "M…L…L…Z" in it: with a palette a handful of
  // elements instead of one per face, which the browser builds and paints 2-3× faster (the slider's redraw)
  const p = m.points, t = m.triangles, c = m.colors;
  const byColor = new Map();
  for (let f = 0; f < m.faces; f++) {
    const a = 2 * t[3 * f], b = 2 * t[3 * f + 1], d = 2 * t[3 * f + 2];
    const tri = `M${p[a]} ${p[a + 1]}L${p[b]} ${p[b + 1]}L${p[d]} ${p[d + 1]}Z`;
    const list = byColor.get(c[f]);
    if (list) list.push(tri); else byColor.set(c[f], [tri]);
  }
  let html = "";
  // a same-color stroke hides the hairline seams browsers leave between abutting triangles
  for (const [col, tris] of byColor) html += `<path fill="${col}" stroke="${col}" d="${tris.join("")}"/>`;
  const svg = $("result");
  svg.setAttribute("viewBox", `0 0 ${m.width} ${m.height}`);
  // about one screen pixel, whatever the photo's size
  svg.setAttribute("stroke-width", String(m.width / (svg.clientWidth || m.width)));
  svg.setAttribute("stroke-linejoin", "round");
  svg.innerHTML = html;
  svg.dataset.faces = String(m.faces);
  $("face-count").textContent = `${m.faces} faces`;
  if (m.palette && m.palette.join() !== S.shownPalette) {
    showSwatches(m.palette);
    S.shownPalette = m.palette.join();  // redraws with the same palette leave the swatches alone
  }
}

// -- the detail brush -------------------------------------------------------------------------------------------
function dab(canvas, ev, size, erase, color) {
  // one round dab of the brush at the pointer, in the canvas's pixels (the photo's working size)
  const r = canvas.getBoundingClientRect();
  const g = canvas.getContext("2d");
  g.globalCompositeOperation = erase ? "destination-out" : "source-over";
  g.fillStyle = color;
  g.beginPath();
  g.arc(((ev.clientX - r.left) / r.width) * canvas.width, ((ev.clientY - r.top) / r.height) * canvas.height,
    (size / 2) * (canvas.width / r.width), 0, 2 * Math.PI);
  g.fill();
}

function grayMap(canvas, unpainted, firstIsBrighter) {
  // the painted canvas as a gray PNG for the server: `unpainted` where nothing is painted, else 255 where
  // the paint's first color channel wins (firstIsBrighter(r, g, b)), 0 where the other one does
  const src = canvas.getContext("2d").getImageData(0, 0, canvas.width, canvas.height).data;
  const out = document.createElement("canvas");
  out.width = canvas.width;
  out.height = canvas.height;
  const g = out.getContext("2d");
  const img = g.createImageData(canvas.width, canvas.height);
  for (let i = 0; i < src.length; i += 4) {
    const v = src[i + 3] < 128 ? unpainted : firstIsBrighter(src[i], src[i + 1], src[i + 2]) ? 255 : 0;
    img.data[i] = img.data[i + 1] = img.data[i + 2] = v;
    img.data[i + 3] = 255;
  }
  g.putImageData(img, 0, 0);
  return new Promise((resolve) => out.toBlob(resolve, "image/png"));
}

function brushAt(ev) {
  const tool = document.querySelector("input[name=tool]:checked").value;
  dab($("brush"), ev, Number($("brush-size").value), tool === "erase", tool === "more" ? "rgb(0,200,0)" : "rgb(200,0,0)");
  S.brushDirty = true;
}

function weightMap() {
  // the weight map the server ranks with: more (green) = 255, less (red) = 0, unpainted = 64
  return grayMap($("brush"), 64, (r, g) => g > r);
}

// -- the subject brush and the color plan ----------------------------------------------------------------------
function setSubjectPainting(on) {
  $("paint-subject").checked = on;
  $("subject-brush").classList.toggle("active", on);
}

function subjectAt(ev) {
  const tool = document.querySelector("input[name=subject-tool]:checked").value;
  dab($("subject-brush"), ev, Number($("subject-size").value), tool === "auto",
    tool === "subject" ? "rgb(40,90,255)" : "rgb(255,150,0)");
  S.subjectDirty = true;
}

function subjectMap() {
  // the plan's subject map: subject (blue) = 255, background (orange) = 0, unpainted = 128 (let it decide)
  return grayMap($("subject-brush"), 128, (r, g, b) => b > r);
}

function showOverlay() {
  $("plan-overlay").hidden = !($("plan-show").checked && S.planJob);
}

async function makePlan() {
  if (!S.photo) throw new Error("upload a photo first (or pick an example)");
  const pal = paletteSpec();
  if (!pal) throw new Error("the color plan maps the photo onto a palette: pick one first");
  const seq = ++S.planSeq;
  const form = new FormData();
  form.append("palette", pal);
  form.append("detail", $("detail").value);
  form.append("faces", $("faces").value);
  form.append("seed", $("seed").value || "0");
  if (S.subjectDirty) form.append("subject", await subjectMap(), "subject.png");
  else form.append("clear", "1");
  status("Making the color plan…");
  const job = await api(`/api/photos/${S.photo.photo}/plan`, { method: "POST", body: form });
  const st = await watch(job.job);
  if (seq !== S.planSeq) return;  // a newer stroke asked for another plan meanwhile
  if (st.state !== "done") throw new Error(st.error || `the plan was ${st.state}`);
  const ov = $("plan-overlay");
  await new Promise((resolve) => {
    ov.onload = ov.onerror = resolve;
    ov.src = `/api/jobs/${job.job}/overlay.png`;
  });
  S.planJob = job.job;
  S.plans += 1;
  showOverlay();
  const share = Math.round(100 * st.subject_share);
  status(`Color plan: subject ${share} % of the photo${st.subject ? ", with your painted subject" : " (automatic)"}, in ${st.seconds} s.`);
}

function replan() {
  // a control the plan depends on changed: redo the plan shown (nothing to do before the first)
  if (!S.planJob) return null;
  if (!paletteSpec()) {  // no palette, no plan: hide the old one rather than show a stale overlay
    S.planJob = null;
    showOverlay();
    return null;
  }
  return makePlan();
}

// -- other methods (alps): a background job with live progress --------------------------------------------------
async function runJob() {
  if (!S.photo) throw new Error("upload a photo first (or pick an example)");
  clearError();
  const body = {
    method: $("method").value,
    faces: Number($("faces").value),
    palette: paletteSpec(),
    colors: $("colors").value || null,
    seed: Number($("seed").value || 0),
    detail: Number($("detail").value),
    options: methodOptions(),
  };
  const job = await api(`/api/photos/${S.photo.photo}/stylize`, {
    method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body),
  });
  S.running = job.job;
  $("timing").textContent = "";
  $("run").disabled = true;
  $("cancel").disabled = false;
  $("progress").value = 0;
  status(`${body.method}: ${describe(job)}`);
  const st = await watch(job.job, (e) => {
    $("progress").value = e.step / e.steps;
    $("face-count").textContent = `${e.faces} faces`;
    $("loss").textContent = e.loss != null ? `· loss ${e.loss.toPrecision(4)}` : "";
    $("job-state").textContent = `step ${e.step} of ${e.steps}`;
    status(`${body.method}: step ${e.step} of ${e.steps}, ${e.faces} faces`);
    if (e.mesh) drawMesh(e.mesh);
  });
  S.running = null;
  $("run").disabled = false;
  $("cancel").disabled = true;
  if (st.state === "done") {
    $("progress").value = 1;
    drawMesh(st.mesh);
    if (st.loss != null) $("loss").textContent = `· loss ${st.loss.toPrecision(4)}`;
    S.resultJob = job.job;
    setDownloads(true);
    status(`${body.method}: ${st.mesh.faces} faces in ${st.seconds} s${st.subject ? ", with your painted subject" : ""}`);
  } else if (st.state === "cancelled") {
    status(`${body.method}: cancelled`);
  } else {
    throw new Error(st.error || `the job ${st.state}`);
  }
}

// -- downloads ---------------------------------------------------------------------------------------------------
function setDownloads(on) {
  for (const b of document.querySelectorAll(".dl")) b.disabled = !on;
  $("dl-kind").disabled = !on;
}

async function download(what) {
  const job = S.resultJob;
  if (!job) throw new Error("make a mesh first");
  const q = job === S.rankJob ? meshQuery() : new URLSearchParams();
  if (!["svg", "png", "json"].includes(what)) q.set("width_mm", $("width-mm").value);
  status(`Preparing ${what}…`);
  const res = await fetch(`/api/jobs/${job}/download/${what}?${q}`);
  if (!res.ok) {
    let msg = `the server answered ${res.status}`;
    try { msg = (await res.json()).error || msg; } catch (_) { /* keep */ }
    throw new Error(msg);
  }
  const name = (res.headers.get("content-disposition") || "").match(/filename="([^"]+)"/);
  const url = URL.createObjectURL(await res.blob());
  const a = document.createElement("a");
  a.href = url;
  a.download = name ? name[1] : `lowpoly.${what}`;
  document.body.appendChild(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 60000);
  status(`Downloaded ${a.download}`);
}

// -- wiring ----------------------------------------------------------------------------------------------------
function wire() {
  $("file").addEventListener("change", guarded(() => uploadFile($("file").files[0])));
  const drop = $("drop");
  drop.addEventListener("dragover", (e) => { e.preventDefault(); drop.classList.add("over"); });
  drop.addEventListener("dragleave", () => drop.classList.remove("over"));
  drop.addEventListener("drop", guarded((e) => { e.preventDefault(); drop.classList.remove("over"); return uploadFile(e.dataTransfer.files[0]); }));
  $("use-example").addEventListener("click", guarded(() => {
    const form = new FormData();
    form.append("example", $("example").value);
    return upload(form);
  }));
  $("method").addEventListener("change", guarded(methodChanged));
  $("palette").addEventListener("change", paletteChanged);
  $("palette-k").addEventListener("change", paletteChanged);
  $("palette-hex").addEventListener("change", paletteChanged);
  $("palette-file").addEventListener("change", guarded(async () => {
    const f = $("palette-file").files[0];
    if (!f) return;
    const form = new FormData();
    form.append("file", f, f.name);
    const p = await api("/api/palette", { method: "POST", body: form });
    $("palette-hex").value = p.hex.join(",");
    paletteChanged();
  }));
  $("colors").addEventListener("change", liveRedraw);
  $("faces").addEventListener("input", () => { $("faces-value").textContent = $("faces").value; liveRedraw(); });
  $("contrast").addEventListener("input", () => { $("contrast-value").textContent = $("contrast").value; liveRedraw(); });
  $("superpixels").addEventListener("change", guarded(startRank));
  const c = $("brush");
  c.addEventListener("pointerdown", (e) => { S.painting = true; c.setPointerCapture(e.pointerId); brushAt(e); });
  c.addEventListener("pointermove", (e) => { if (S.painting) brushAt(e); });
  c.addEventListener("pointerup", guarded(async () => { if (!S.painting) return; S.painting = false; await startRank(); }));
  $("brush-clear").addEventListener("click", guarded(async () => {
    c.getContext("2d").clearRect(0, 0, c.width, c.height);
    S.brushDirty = false;
    await startRank();
  }));
  const sc = $("subject-brush");
  $("paint-subject").addEventListener("change", () => setSubjectPainting($("paint-subject").checked));
  sc.addEventListener("pointerdown", (e) => { S.painting = true; sc.setPointerCapture(e.pointerId); subjectAt(e); });
  sc.addEventListener("pointermove", (e) => { if (S.painting) subjectAt(e); });
  sc.addEventListener("pointerup", guarded(async () => { if (!S.painting) return; S.painting = false; await makePlan(); }));
  $("subject-clear").addEventListener("click", guarded(async () => {
    sc.getContext("2d").clearRect(0, 0, sc.width, sc.height);
    S.subjectDirty = false;
    await replan();
  }));
  $("plan-run").addEventListener("click", guarded(makePlan));
  $("plan-show").addEventListener("change", showOverlay);
  $("detail").addEventListener("input", () => { $("detail-value").textContent = $("detail").value; });
  $("detail").addEventListener("change", guarded(replan));
  $("palette").addEventListener("change", guarded(replan));
  $("run").addEventListener("click", guarded(runJob));
  $("cancel").addEventListener("click", guarded(async () => { if (S.running) await api(`/api/jobs/${S.running}/cancel`, { method: "POST" }); }));
  for (const b of document.querySelectorAll(".dl")) b.addEventListener("click", guarded(() => download(b.dataset.what)));
  $("dl-kind").addEventListener("click", guarded(() => download($("kind").value)));
}

wire();
guarded(init)();

// protodisk viewer: the server renders 8-bit values, this page applies the palette.
"use strict";

const canvas = document.getElementById("view");
const context = canvas.getContext("2d");
const $ = (id) => document.getElementById(id);

const state = {
  snapshots: [], index: 0, playing: null,
  center: [0, 0, 0],
  // Rows: the image's right, its up, and the direction towards the viewer (world coordinates).
  rotation: [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
  width: 60, pixels: canvas.width,
  follow: false,
  palettes: {}, values: null, limits: null,
  client: Math.random().toString(36).slice(2), seq: 0, renders: 0, pending: null,
};
window.viewerState = state;

const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const norm = (a) => Math.hypot(a[0], a[1], a[2]);
const scaled = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];

function rotate(v, axis, angle) {
  // Rodrigues' formula about a unit axis.
  const c = Math.cos(angle), s = Math.sin(angle);
  return add(add(scaled(v, c), scaled(cross(axis, v), s)), scaled(axis, dot(axis, v) * (1 - c)));
}

function followView() {
  const snap = state.snapshots[state.index];
  if (!snap || !snap.planets.length || !snap.star) return;
  const planet = snap.planets[0], star = snap.star;
  const radial = [planet[0] - star[0], planet[1] - star[1], 0];
  const r = norm(radial);
  if (!(r > 0)) return;
  const right = scaled(radial, 1 / r);
  state.rotation = [right, cross([0, 0, 1], right), [0, 0, 1]];
  state.center = planet.slice();
}

function query() {
  const [, up, toward] = state.rotation;
  const params = new URLSearchParams({
    snapshot: state.index, center: state.center.join(","),
    look: scaled(toward, -1).join(","), up: up.join(","),
    width: state.width, pixels: state.pixels,
    quantity: $("quantity").value, scale: $("scale").value,
    client: state.client, seq: ++state.seq,
  });
  if ($("members").checked) params.set("members", "0");
  else if ($("filter-array").value && $("filter-low").value !== "" && $("filter-high").value !== "") {
    params.set("select", `${$("filter-array").value}:${$("filter-low").value}:${$("filter-high").value}`);
  }
  return params;
}

async function render() {
  if (state.follow) followView();
  if (state.pending) state.pending.abort();  // a newer request replaces a stale one
  const controller = new AbortController();
  state.pending = controller;
  try {
    const response = await fetch(`/api/render?${query()}`, { signal: controller.signal });
    if (response.status === 409) return;
    if (!response.ok) {
      $("status").textContent = (await response.json()).error;
      return;
    }
    state.values = new Uint8Array(await response.arrayBuffer());
    state.limits = [response.headers.get("X-Low"), response.headers.get("X-High"), decodeURIComponent(response.headers.get("X-Unit"))];
    state.renders += 1;
    $("status").textContent = `${$("quantity").value}: ${Number(state.limits[0]).toPrecision(3)} to ${Number(state.limits[1]).toPrecision(3)} ${state.limits[2]}`;
    draw();
  } catch (error) {
    if (error.name !== "AbortError") $("status").textContent = String(error);
  } finally {
    if (state.pending === controller) state.pending = null;
  }
}

function project(position) {
  const [right, up] = state.rotation;
  const local = [position[0] - state.center[0], position[1] - state.center[1], position[2] - state.center[2]];
  const pixel = state.width / state.pixels;
  return [(dot(local, right) + state.width / 2) / pixel, (state.width / 2 - dot(local, up)) / pixel];
}

function draw() {
  if (!state.values) return;
  const colours = state.palettes[$("palette").value];
  const low = Number($("low").value), high = Math.max(Number($("high").value), low + 1);
  const image = context.createImageData(state.pixels, state.pixels);
  for (let i = 0; i < state.values.length; i++) {
    const k = Math.min(255, Math.max(0, Math.round((state.values[i] - low) * 255 / (high - low))));
    image.data[4 * i] = colours[3 * k];
    image.data[4 * i + 1] = colours[3 * k + 1];
    image.data[4 * i + 2] = colours[3 * k + 2];
    image.data[4 * i + 3] = 255;
  }
  context.putImageData(image, 0, 0);
  const snap = state.snapshots[state.index];
  context.strokeStyle = "cyan";
  context.fillStyle = "cyan";
  context.font = "13px sans-serif";
  if (snap) {
    const marks = (snap.star ? [["star", snap.star]] : []).concat(snap.planets.map((p, k) => [`planet ${k}`, p]));
    for (const [name, position] of marks) {
      const [u, v] = project(position);
      context.beginPath();
      context.arc(u, v, 5, 0, 2 * Math.PI);
      context.stroke();
      context.fillText(name, u + 7, v - 7);
    }
    context.fillText(`t = ${snap.time_years.toFixed(2)} yr`, 10, 20);
  }
  // Scale bar: a round length near a fifth of the width.
  const target = state.width / 5, power = 10 ** Math.floor(Math.log10(target));
  const length = [1, 2, 5, 10].map((m) => m * power).filter((l) => l <= target).pop();
  const bar = length * state.pixels / state.width;
  context.fillRect(20, state.pixels - 25, bar, 4);
  context.fillText(`${length} AU`, 20, state.pixels - 32);
}

function setSnapshot(index) {
  state.index = index;
  $("time").value = index;
  const snap = state.snapshots[index];
  $("clock").textContent = `t = ${snap.time_years.toFixed(2)} yr (${snap.file})`;
  render();
}

let dragging = null;
canvas.addEventListener("mousedown", (event) => {
  dragging = { x: event.clientX, y: event.clientY, pan: event.shiftKey };
});
window.addEventListener("mouseup", () => { dragging = null; });
window.addEventListener("mousemove", (event) => {
  if (!dragging) return;
  const dx = event.clientX - dragging.x, dy = event.clientY - dragging.y;
  if (dx === 0 && dy === 0) return;
  dragging.x = event.clientX;
  dragging.y = event.clientY;
  const [right, up] = state.rotation;
  if (dragging.pan) {
    const pixel = state.width / state.pixels;
    state.center = add(state.center, add(scaled(right, -dx * pixel), scaled(up, dy * pixel)));
  } else {
    state.follow = false;
    // Trackball: turn about the screen axis perpendicular to the drag.
    const axis = add(scaled(up, dx), scaled(right, dy));
    const length = norm(axis);
    const angle = -Math.PI * Math.hypot(dx, dy) / state.pixels;
    const unit = scaled(axis, 1 / length);
    state.rotation = state.rotation.map((row) => rotate(row, unit, angle));
  }
  render();
});
canvas.addEventListener("wheel", (event) => {
  event.preventDefault();
  state.width *= event.deltaY > 0 ? 1.15 : 1 / 1.15;
  render();
}, { passive: false });

$("face-on").onclick = () => { state.follow = false; state.rotation = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]; state.center = [0, 0, 0]; render(); };
$("edge-on").onclick = () => { state.follow = false; state.rotation = [[1, 0, 0], [0, 0, 1], [0, -1, 0]]; state.center = [0, 0, 0]; render(); };
$("follow").onclick = () => { state.follow = true; state.width = Math.min(state.width, 6); render(); };
$("time").oninput = () => setSnapshot(Number($("time").value));
$("play").onclick = () => {
  if (state.playing) {
    clearInterval(state.playing);
    state.playing = null;
    $("play").textContent = "Play";
    return;
  }
  $("play").textContent = "Pause";
  state.playing = setInterval(() => setSnapshot((state.index + 1) % state.snapshots.length), 700);
};
for (const id of ["quantity", "scale", "filter-array", "filter-low", "filter-high", "members"]) {
  $(id).onchange = render;
}
for (const id of ["palette", "low", "high"]) {
  $(id).oninput = draw;  // client-side only: no new render
  $(id).onchange = draw;
}

async function start() {
  const [snapshots, palettes] = await Promise.all([
    fetch("/api/snapshots").then((r) => r.json()),
    fetch("/api/palettes").then((r) => r.json()),
  ]);
  state.snapshots = snapshots;
  state.palettes = palettes;
  for (const name of Object.keys(palettes)) $("palette").add(new Option(name, name));
  const arrays = snapshots.length ? snapshots[0].arrays : [];
  for (const name of arrays) {
    $("quantity").add(new Option(name, name));
    $("filter-array").add(new Option(name, name));
  }
  $("time").max = Math.max(0, snapshots.length - 1);
  const last = snapshots[snapshots.length - 1];
  if (last) {
    const extent = Math.max(...last.planets.map((p) => Math.hypot(p[0], p[1])), 10);
    state.width = Math.max(60, 4.5 * extent);
  }
  setSnapshot(0);
}
start();

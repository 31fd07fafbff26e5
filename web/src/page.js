// The offline 3-D page: the printed parts placed by their frames, one slider per actuator, a
// read-out of the end effector, the singularity map, frame axes and a trajectory player.
// The data (the controller's model, the parts, the meshes) is a JSON block in the page itself,
// written by mperl_compiler/backends/page.py.

import {
  AmbientLight,
  AxesHelper,
  Box3,
  BoxGeometry,
  BufferAttribute,
  BufferGeometry,
  Color,
  DirectionalLight,
  Float32BufferAttribute,
  GridHelper,
  LineBasicMaterial,
  LineSegments,
  Matrix4,
  Mesh,
  MeshLambertMaterial,
  PerspectiveCamera,
  Points,
  PointsMaterial,
  Scene,
  Vector3,
  WebGLRenderer,
} from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import { Mechanism, multiply, rpy } from "./kinematics.js";

const MAX_SMOOTH_TRIANGLES = 200000; // antialiased up to this many triangles (see below)
const started = performance.now();
const data = JSON.parse(document.getElementById("mperl-data").textContent);
const timing = { script: started, data: performance.now() - started };
const mech = new Mechanism(data.model);
const frameIndex = new Map(mech.components.map((f, i) => [f.name, i]));
let q = data.model.home.slice();

// ---------------------------------------------------------------- scene
const view = document.getElementById("view");
// Triangles drawn: past a few hundred thousand, a software renderer (a browser without a GPU,
// headless Chromium) takes seconds per frame with multisampling, so it is left off there.
const triangles = data.parts.reduce((sum, p) => {
  const m = data.meshes[p.mesh];
  return sum + (m.indices.length * 3) / 4 / (m.wide ? 4 : 2) / 3;
}, 0);
const renderer = new WebGLRenderer({ antialias: triangles <= MAX_SMOOTH_TRIANGLES, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio);
view.appendChild(renderer.domElement);
const scene = new Scene();
scene.background = new Color(0xf4f5f7);
const camera = new PerspectiveCamera(40, 1, 0.001, 1000);
camera.up.set(0, 0, 1); // the model's z is up
scene.add(new AmbientLight(0xffffff, 1.2));
const sun = new DirectionalLight(0xffffff, 2.2);
scene.add(sun);
const controls = new OrbitControls(camera, renderer.domElement);
controls.addEventListener("change", render);

function decode(base64, Type) {
  const text = atob(base64);
  const bytes = new Uint8Array(text.length);
  for (let i = 0; i < text.length; i++) bytes[i] = text.charCodeAt(i);
  return new Type(bytes.buffer);
}

/** A mesh of the page data: vertices quantised to 16 bits over its box, indexed triangles. */
function geometry(m) {
  const raw = decode(m.vertices, Uint16Array);
  const positions = new Float32Array(raw.length);
  for (let i = 0; i < raw.length; i++) {
    const axis = i % 3;
    positions[i] = m.lo[axis] + (raw[i] / 65535) * (m.hi[axis] - m.lo[axis]);
  }
  const g = new BufferGeometry();
  g.setAttribute("position", new BufferAttribute(positions, 3));
  g.setIndex(new BufferAttribute(decode(m.indices, m.wide ? Uint32Array : Uint16Array), 1));
  return g;
}

const geometries = data.meshes.map(geometry);
timing.meshes = performance.now() - started;
const materials = new Map();
function material(colour) {
  if (!materials.has(colour)) {
    materials.set(colour, new MeshLambertMaterial({ color: colour, flatShading: true }));
  }
  return materials.get(colour);
}

function placed(object, frame, local) {
  object.matrixAutoUpdate = false;
  scene.add(object);
  return { object, frame: frameIndex.get(frame), local: local.flat() };
}

const pieces = data.parts.map((p) => placed(new Mesh(geometries[p.mesh], material(p.colour)), p.frame, p.mesh_to_frame));
for (const box of data.motors) {
  const [x, y, z] = box.size;
  pieces.push(placed(new Mesh(new BoxGeometry(x, y, z), material("#3a3d42")), box.frame, box.pose));
}

// Cables are strings between two frames' origins: their shape follows the joint.
const cableGeometry = new BufferGeometry();
cableGeometry.setAttribute("position", new Float32BufferAttribute(new Float32Array(6 * data.cables.length), 3));
scene.add(new LineSegments(cableGeometry, new LineBasicMaterial({ color: 0xb02020 })));

// Frame axes of every component frame (hidden until asked for).
const axes = mech.components.map(() => {
  const a = new AxesHelper(data.scale * 0.06);
  a.matrixAutoUpdate = false;
  a.visible = false;
  scene.add(a);
  return a;
});

// The workspace and singularity map: reachable points coloured by their distance to a
// singularity (red near one, green far), as the report measured it.
const mapPoints = (() => {
  const smap = data.singularity_map;
  if (!smap) return null;
  const xyz = [];
  const rgb = [];
  const t0 = smap.threshold || 1e-3;
  smap.points.forEach((p, i) => {
    const msv = smap.msv[i];
    if (msv === null) return;
    const t = Math.max(0, Math.min(1, Math.log10(Math.max(msv, 1e-12) / t0) / 2));
    xyz.push(...p);
    const c = new Color().setHSL(t / 3, 0.85, 0.45);
    rgb.push(c.r, c.g, c.b);
  });
  const g = new BufferGeometry();
  g.setAttribute("position", new Float32BufferAttribute(xyz, 3));
  g.setAttribute("color", new Float32BufferAttribute(rgb, 3));
  const pts = new Points(g, new PointsMaterial({ size: 6, sizeAttenuation: false, vertexColors: true }));
  pts.visible = false;
  scene.add(pts);
  return pts;
})();

const grid = new GridHelper(data.scale * 2, 20, 0xb8bcc4, 0xd8dbe0);
grid.rotation.x = Math.PI / 2; // in the xy plane
grid.position.z = data.floor;
scene.add(grid);

function place() {
  const poses = mech.componentPoses(q);
  const m = new Matrix4();
  for (const p of pieces) {
    m.fromArray(multiply(poses[p.frame], p.local)).transpose(); // row-major to three's columns
    p.object.matrix.copy(m);
  }
  poses.forEach((T, i) => axes[i].matrix.fromArray(T).transpose());
  const line = cableGeometry.attributes.position;
  data.cables.forEach(([a, b], k) => {
    const A = poses[frameIndex.get(a)];
    const B = poses[frameIndex.get(b)];
    line.setXYZ(2 * k, A[3], A[7], A[11]);
    line.setXYZ(2 * k + 1, B[3], B[7], B[11]);
  });
  line.needsUpdate = true;
}

function render() {
  renderer.render(scene, camera);
}

function resize() {
  const w = view.clientWidth;
  const h = view.clientHeight;
  renderer.setSize(w, h, false);
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
  render();
}

// ---------------------------------------------------------------- controls and read-out
const panel = document.getElementById("sliders");
const sliders = mech.actuated.map((v) => {
  const variable = mech.variables[v];
  const row = document.createElement("label");
  row.className = "slider";
  const name = document.createElement("span");
  name.textContent = variable.name;
  const input = document.createElement("input");
  Object.assign(input, { type: "range", min: variable.lo, max: variable.hi, step: "any" });
  input.dataset.name = variable.name;
  const value = document.createElement("output");
  row.append(name, input, value);
  panel.appendChild(row);
  input.addEventListener("input", () => move({ [variable.name]: Number(input.value) }));
  return { input, value, v, unit: variable.unit };
});

const readout = document.getElementById("readout");
const mark = document.getElementById("mark");
let last = { ms: 0, reached: true, residual: 0 };

/** Drive the motors to ``values`` ({name: value}; the others stay): the passive joints follow. */
function move(values) {
  const t0 = performance.now();
  const target = mech.actuated.map((v) => {
    const name = mech.variables[v].name;
    return name in values ? Math.min(mech.hi[v], Math.max(mech.lo[v], Number(values[name]))) : q[v];
  });
  const result = mech.follow(q, target);
  q = result.q;
  const residual = mech.closures.length ? mech.closureError(q) : 0;
  last = { ms: performance.now() - t0, reached: result.reached, residual };
  show();
  return result.reached;
}

function show() {
  place();
  for (const s of sliders) {
    s.input.value = q[s.v];
    s.value.textContent = `${q[s.v].toFixed(4)} ${s.unit}`;
  }
  const T = mech.pose(q);
  const [roll, pitch, yaw] = rpy(T);
  readout.dataset.pose = JSON.stringify(T);
  readout.textContent =
    `x ${T[3].toFixed(4)}  y ${T[7].toFixed(4)}  z ${T[11].toFixed(4)} m\n` +
    `roll ${roll.toFixed(3)} pitch ${pitch.toFixed(3)} yaw ${yaw.toFixed(3)} rad\n` +
    `closure residual ${last.residual.toExponential(1)}, ${last.ms.toFixed(1)} ms`;
  mark.hidden = last.reached;
  mark.textContent = last.reached
    ? ""
    : "The motors cannot take the mechanism to those values from here (it cannot be assembled" +
      " there, or only past a singularity): it stays where it was.";
  render();
}

document.getElementById("home").addEventListener("click", () => {
  q = data.model.home.slice();
  last = { ms: 0, reached: true, residual: mech.closures.length ? mech.closureError(q) : 0 };
  show();
});
const toggle = (id, objects) =>
  document.getElementById(id).addEventListener("change", (e) => {
    for (const o of objects) o.visible = e.target.checked;
    render();
  });
toggle("show-map", mapPoints ? [mapPoints] : []);
toggle("show-axes", axes);
if (!mapPoints) document.getElementById("show-map").disabled = true;

// ---------------------------------------------------------------- trajectories
// A trajectory is what robot.trajectory(...) returns (a list of {actuator: value}), saved as
// JSON by the controller's save_trajectory(path, configurations).
let trajectory = [];
let playing = null;
const status = document.getElementById("trajectory-status");

function loadTrajectory(list) {
  const path = Array.isArray(list) ? list : list.path;
  if (!Array.isArray(path) || !path.every((c) => c && typeof c === "object")) {
    throw new Error("a trajectory is a JSON list of {actuator: value} objects");
  }
  trajectory = path;
  status.textContent = `${path.length} configurations loaded`;
}

function play(onDone) {
  if (playing !== null) cancelAnimationFrame(playing);
  let k = 0;
  const stepOnce = () => {
    if (k >= trajectory.length) {
      playing = null;
      status.textContent = `played ${trajectory.length} configurations`;
      if (onDone) onDone(true);
      return;
    }
    if (!move(trajectory[k])) {
      playing = null;
      status.textContent = `stopped at configuration ${k}: it does not assemble`;
      if (onDone) onDone(false);
      return;
    }
    status.textContent = `configuration ${++k} of ${trajectory.length}`;
    playing = requestAnimationFrame(stepOnce);
  };
  stepOnce();
}

document.getElementById("trajectory-file").addEventListener("change", async (e) => {
  const file = e.target.files[0];
  if (!file) return;
  try {
    loadTrajectory(JSON.parse(await file.text()));
  } catch (err) {
    status.textContent = String(err.message || err);
  }
});
document.getElementById("play").addEventListener("click", () => play());

// ---------------------------------------------------------------- start
/** Look at the whole robot at home (its parts' box; the frames' where nothing is printed). */
function frameView() {
  place();
  scene.updateMatrixWorld(true);
  const box = new Box3();
  for (const p of pieces) box.expandByObject(p.object);
  if (box.isEmpty()) box.setFromCenterAndSize(new Vector3(...data.centre), new Vector3(1, 1, 1).multiplyScalar(data.scale));
  const centre = box.getCenter(new Vector3());
  const radius = Math.max(box.getSize(new Vector3()).length() / 2, 1e-3);
  const distance = (1.15 * radius) / Math.sin(((camera.fov / 2) * Math.PI) / 180);
  camera.position.copy(centre).add(new Vector3(0.9, -1.6, 0.9).normalize().multiplyScalar(distance));
  camera.near = distance / 100;
  camera.far = distance * 20;
  camera.updateProjectionMatrix();
  controls.target.copy(centre);
  sun.position.copy(camera.position).add(new Vector3(0, 0, distance));
  controls.update();
  grid.scale.setScalar((4 * radius) / (data.scale * 2));
  grid.position.set(centre.x, centre.y, box.min.z);
}
document.title = `${data.module}: mperl`;
document.getElementById("title").textContent = `${data.module} (${data.source})`;
frameView();
window.addEventListener("resize", resize);
last.residual = mech.closures.length ? mech.closureError(q) : 0;
timing.scene = performance.now() - started;
show();
resize();
timing.rendered = performance.now() - started;
// Drawn: the first frame on the screen (the GPU compiles its shaders on the way there).
requestAnimationFrame(() => requestAnimationFrame(() => (timing.drawn = performance.now())));

// For scripts and tests: the same operations as the controls.
window.mperlPage = {
  actuators: mech.actuated.map((v) => mech.variables[v].name),
  move,
  state: () => ({
    values: Object.fromEntries(mech.actuated.map((v) => [mech.variables[v].name, q[v]])),
    pose: JSON.parse(readout.dataset.pose),
    reached: last.reached,
    residual: last.residual,
    ms: last.ms,
  }),
  frames: () => Object.fromEntries(mech.componentPoses(q).map((T, i) => [mech.components[i].name, T])),
  partMatrices: () => pieces.slice(0, data.parts.length).map((p) => p.object.matrix.elements.slice()),
  loadTrajectory,
  play: () => new Promise((resolve) => play(resolve)),
  timing,
  triangles,
  ready: true,
};

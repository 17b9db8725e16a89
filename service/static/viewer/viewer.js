// The plan viewer: the plan's scene.glb with orbit controls, a slider that plays the
// trajectory (hand frame, fingers and contact sites per step, from the scene's extras), and
// the plan's numbers. Everything is served by the service itself.
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";

const BACKGROUND = 0xf4f6f8;
const base = window.location.pathname.replace(/\/view\/?$/, "");
const $ = (id) => document.getElementById(id);

function setState(s) {
  document.body.dataset.state = s;
  $("state").textContent = s;
}

function fmt(x, digits = 3) {
  if (x === null || x === undefined) return "n/a";
  if (typeof x === "number") return Number(x.toPrecision(digits)).toString();
  return String(x);
}

function row(table, key, value) {
  const tr = table.insertRow();
  tr.insertCell().textContent = key;
  tr.insertCell().textContent = value;
}

function showNumbers(plan, extras) {
  $("title").textContent = `Plan ${plan.id}`;
  const t = $("numbers");
  const m = plan.metrics, f = plan.forces;
  const start = plan.trajectory.length ? plan.trajectory[0].task_error : null;
  row(t, "status", plan.status);
  if (plan.message) row(t, "message", plan.message);
  row(t, "task error", `${fmt(start)} \u2192 ${fmt(m.task_error)}`);
  row(t, "epsilon", fmt(m.epsilon));
  row(t, "wrench rank", String(m.wrench_rank));
  row(t, "force closure", m.force_closure ? "yes" : "no");
  row(t, "grip forces", `${f.status}${f.holds ? ", hold" : ", do not hold"}`);
  if (f.margin !== null && f.margin !== undefined) row(t, "force margin [N]", fmt(f.margin));
  row(t, "hand", plan.hand ? `${plan.hand} (${extras.hand_geometry || "n/a"} geometry)` : "none");
  if (extras.arm) row(t, "arm", `${extras.arm}${extras.arm_reachable ? "" : " (unreachable)"}`);
  row(t, "steps", String(plan.trajectory.length));
  const c = $("contacts");
  for (const contact of plan.contacts) {
    const force = contact.force.some((x) => x === null) ? null : contact.force;
    const norm = force ? Math.hypot(...force) : null;
    const text = force ? `${fmt(norm)} N (${force.map((x) => fmt(x, 2)).join(", ")})` : "no grip force";
    row(c, contact.finger || "site", text);
  }
  if (extras.note) {
    $("note").textContent = extras.note;
    $("note").hidden = false;
  }
}

function nodesByName(gltf) {
  const names = gltf.parser.json.nodes.map((n) => n.name);
  const out = new Map();
  for (const [object, where] of gltf.parser.associations) {
    if (where && where.nodes !== undefined && object.isObject3D) out.set(names[where.nodes], object);
  }
  return out;
}

function frame(camera, controls, object) {
  const box = new THREE.Box3().setFromObject(object);
  const centre = box.getCenter(new THREE.Vector3());
  const radius = Math.max(box.getSize(new THREE.Vector3()).length() / 2, 0.05);
  controls.target.copy(centre);
  camera.position.copy(centre).add(new THREE.Vector3(1.6, -2.2, 1.3).multiplyScalar(radius * 1.1));
  camera.near = radius / 100;
  camera.far = radius * 100;
  camera.updateProjectionMatrix();
  controls.update();
}

async function main() {
  const view = $("view");
  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio);
  renderer.setSize(view.clientWidth, view.clientHeight);
  view.prepend(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(BACKGROUND);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x667788, 2.0));
  const sun = new THREE.DirectionalLight(0xffffff, 1.5);
  sun.position.set(1, -1, 2);
  scene.add(sun);
  const camera = new THREE.PerspectiveCamera(45, view.clientWidth / view.clientHeight, 0.001, 100);
  camera.up.set(0, 0, 1);
  const controls = new OrbitControls(camera, renderer.domElement);
  const render = () => renderer.render(scene, camera);
  controls.addEventListener("change", render);
  window.addEventListener("resize", () => {
    camera.aspect = view.clientWidth / view.clientHeight;
    camera.updateProjectionMatrix();
    renderer.setSize(view.clientWidth, view.clientHeight);
    render();
  });

  $("glb").href = `${base}/scene.glb`;
  $("json").href = base;
  $("png").href = `${base}/figure.png`;
  const response = await fetch(base);
  if (!response.ok) throw new Error(`plan: HTTP ${response.status}`);
  const plan = await response.json();
  const gltf = await new GLTFLoader().loadAsync(`${base}/scene.glb`);
  const extras = gltf.parser.json.scenes[0].extras || {};
  scene.add(gltf.scene);
  showNumbers(plan, extras);
  frame(camera, controls, gltf.scene.getObjectByName("object") || gltf.scene);

  const nodes = nodesByName(gltf);
  const steps = extras.steps || [];
  const slider = $("step");
  slider.max = String(Math.max(steps.length - 1, 0));
  slider.value = slider.max;
  const show = (i) => {
    const s = steps[i];
    if (!s) return;
    for (const [name, m] of Object.entries(s.nodes)) {
      const object = nodes.get(name);
      if (!object) continue;
      object.matrixAutoUpdate = false;
      object.matrix.set(...m); // row-major, as the scene's extras keep it
      object.matrixWorldNeedsUpdate = true;
    }
    $("steplabel").textContent =
      `step ${s.step} (${s.agent}, iteration ${s.iteration}): task error ${fmt(s.task_error)}`;
    render();
  };
  slider.addEventListener("input", () => show(Number(slider.value)));
  let timer = null;
  $("play").addEventListener("click", () => {
    if (timer !== null) {
      clearInterval(timer);
      timer = null;
      $("play").textContent = "Play";
      return;
    }
    if (Number(slider.value) >= steps.length - 1) slider.value = "0";
    $("play").textContent = "Pause";
    timer = setInterval(() => {
      const next = Number(slider.value) + 1;
      if (next >= steps.length) {
        $("play").click();
        return;
      }
      slider.value = String(next);
      show(next);
    }, 120);
  });
  show(Number(slider.value));
  render();
  requestAnimationFrame(() => requestAnimationFrame(() => setState("ready")));
}

main().catch((e) => {
  setState("failed");
  window.viewerFail(e && e.message ? e.message : e);
});

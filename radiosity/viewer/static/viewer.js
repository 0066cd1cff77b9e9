// The warplight bake viewer: shows a baked glTF (radiosity bake) unlit, from the scene's camera.
// A bake of a glTF scene keeps the file's nodes: every mesh in it is shown, each with its colours.
//
// The page reports how it went in document.title and #status (for people and for the browser
// test): "ready" once the first frame is drawn with no error, "error: ..." on any error (a
// failed load, an exception, console.error).
//
// Query parameters: file (the glTF to show; default bake.glb, what `radiosity view` serves),
// ui=0 (no panel: the bare canvas, for screenshots), width=W&height=H (a fixed canvas size),
// mode=display|radiance, exposure=STOPS.
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

const params = new URLSearchParams(location.search);
const statusEl = document.getElementById('status');
const errors = [];

function report() {
  if (errors.length) {
    document.title = 'error: ' + errors[0];
    statusEl.textContent = errors.join('\n');
    document.body.dataset.status = 'error';
  }
}
function fail(msg) {
  errors.push(String(msg));
  report();
}
window.addEventListener('error', (e) => fail(e.message || e));
window.addEventListener('unhandledrejection', (e) => fail(e.reason && e.reason.message ? e.reason.message : e.reason));
const consoleError = console.error.bind(console);
console.error = (...args) => { fail(args.map(String).join(' ')); consoleError(...args); };

if (params.get('ui') === '0') document.body.classList.add('bare');

const canvas = document.getElementById('view');
const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
renderer.outputColorSpace = THREE.SRGBColorSpace;   // COLOR_0 is linear: encode to sRGB once, here
renderer.toneMapping = THREE.NoToneMapping;         // the bake's exposure and tone map are already in it
renderer.setPixelRatio(window.devicePixelRatio || 1);
renderer.setClearColor(0x000000, 1);

const scene = new THREE.Scene();
// parts: every baked mesh, with its display colours and radiance (null: the file has none)
let camera = null, controls = null, home = null, parts = [], bake = {}, radiance = false;

function render() {
  if (camera) renderer.render(scene, camera);
}

// width=W&height=H: a canvas of that many CSS pixels at the top left (screenshots), else the window
const fixed = params.has('width') && params.has('height')
  ? [parseInt(params.get('width'), 10), parseInt(params.get('height'), 10)] : null;

function size() {
  const [w, h] = fixed || [window.innerWidth, window.innerHeight];
  renderer.setSize(w, h, true);
  if (!camera) return;
  const aspect = w / h;
  if (camera.isPerspectiveCamera) {
    camera.aspect = aspect;                         // vertical field of view, as our camera
  } else {
    camera.left = -camera.top * aspect;
    camera.right = camera.top * aspect;
  }
  camera.updateProjectionMatrix();
  render();
}

// the tone maps of radiosity.vertex_bake.display_linear
const TONEMAPS = { clamp: (x) => Math.min(x, 1), reinhard: (x) => x / (1 + x) };

function colour() {
  const mode = document.getElementById('mode').value;
  const stops = parseFloat(document.getElementById('exposure').value);
  document.getElementById('exposure-value').textContent = stops.toFixed(1);
  document.getElementById('exposure').disabled = mode !== 'radiance' || !radiance;
  const k = Math.pow(2, stops), tm = TONEMAPS[bake.tonemap] || TONEMAPS.clamp;
  for (const part of parts) {
    const out = part.mesh.geometry.attributes.color;
    if (mode === 'radiance' && radiance) {
      for (let i = 0; i < out.array.length; i++) {
        const x = part.radiance[i] * k;
        out.array[i] = x > 0 ? tm(x) : 0;
      }
    } else {
      out.array.set(part.display);
    }
    out.needsUpdate = true;
  }
  render();
}

function legend(name) {
  document.getElementById('name').textContent = name;
  const f = (x, d) => (typeof x === 'number' ? x.toFixed(d) : '?');
  const lines = [
    `${bake.patches ?? '?'} patches, ${bake.baked_vertices ?? '?'} vertices`,
    `${bake.solver ?? '?'} solver, ${bake.iterations ?? '?'} iterations, residual ` +
      (typeof bake.residual === 'number' ? bake.residual.toExponential(1) : '?') +
      (bake.converged === false ? ' (NOT converged)' : ''),
    `baked in ${f(bake.total_s, 2)} s (form factors ${f(bake.form_factor_s, 2)} s, solve ${f(bake.solve_s, 2)} s)`,
    `exposure ${f(bake.exposure, 1)} stops, ${bake.tonemap ?? '?'} tone map; unit ${bake.unit ?? 'm'}`,
  ];
  document.getElementById('stats').textContent = lines.join('\n');
}

function useCamera(gltf) {
  // the scene's camera: scenes[0].extras.warplight.camera indexes the file's cameras (default the first)
  const src = gltf.cameras && gltf.cameras[Number.isInteger(bake.camera) ? bake.camera : 0];
  gltf.scene.updateMatrixWorld(true);                 // the nodes' transforms, before the bounds
  const box = new THREE.Box3();
  for (const part of parts) box.expandByObject(part.mesh);
  const centre = box.getCenter(new THREE.Vector3());
  const radius = Math.max(box.getSize(new THREE.Vector3()).length() / 2, 1e-6);
  if (src) {
    src.updateWorldMatrix(true, false);
    camera = src.isPerspectiveCamera
      ? new THREE.PerspectiveCamera(src.fov, 1, src.near, src.far)
      : new THREE.OrthographicCamera(src.left, src.right, src.top, src.bottom, src.near, src.far);
    src.matrixWorld.decompose(camera.position, camera.quaternion, new THREE.Vector3());
  } else {                                            // a glTF from elsewhere: look at it from +z
    camera = new THREE.PerspectiveCamera(40, 1, radius * 1e-3, radius * 100);
    camera.position.copy(centre).add(new THREE.Vector3(0, 0, radius * 3));
  }
  const dir = new THREE.Vector3(0, 0, -1).applyQuaternion(camera.quaternion);
  camera.up.set(0, 1, 0).applyQuaternion(camera.quaternion);  // orbit about the camera's own up
  const t = Math.max(centre.clone().sub(camera.position).dot(dir), radius * 1e-3);
  const target = camera.position.clone().addScaledVector(dir, t);  // on the view ray: the first view is exact
  home = { position: camera.position.clone(), quaternion: camera.quaternion.clone(), up: camera.up.clone(),
           target: target.clone() };
  controls = new OrbitControls(camera, canvas);
  controls.target.copy(target);
  controls.update();
  camera.quaternion.copy(home.quaternion);            // lookAt may round: keep the file's rotation
  controls.addEventListener('change', render);
}

function reset() {
  if (!home) return;
  camera.position.copy(home.position);
  camera.up.copy(home.up);
  controls.target.copy(home.target);
  controls.update();
  camera.quaternion.copy(home.quaternion);
  render();
}

const file = params.get('file') || 'bake.glb';
new GLTFLoader().load(file, (gltf) => {
  try {
    const extras = (gltf.parser.json.scenes && gltf.parser.json.scenes[0].extras) || {};
    bake = extras.warplight || {};
    const meshes = [];
    gltf.scene.traverse((o) => { if (o.isMesh) meshes.push(o); });
    if (!meshes.length) throw new Error(`${file} holds no mesh`);
    const material = new THREE.MeshBasicMaterial({ vertexColors: true, side: THREE.FrontSide });
    for (const mesh of meshes) {
      const geom = mesh.geometry;
      if (!geom.attributes.color) throw new Error(`${file} has no COLOR_0`);
      // COLOR_0 may be RGBA or normalised integers: work on a float RGB copy
      const n = geom.attributes.position.count, c = geom.attributes.color;
      const display = new Float32Array(n * 3);
      for (let i = 0; i < n; i++) { display[3 * i] = c.getX(i); display[3 * i + 1] = c.getY(i); display[3 * i + 2] = c.getZ(i); }
      geom.setAttribute('color', new THREE.BufferAttribute(display.slice(), 3));
      const r = geom.attributes._radiance ? Float32Array.from(geom.attributes._radiance.array) : null;
      mesh.material = material;
      parts.push({ mesh, display, radiance: r });
    }
    radiance = parts.every((part) => part.radiance);
    scene.add(gltf.scene);
    useCamera(gltf);
    legend(gltf.scene.name || extras.name || file);

    const exposure = document.getElementById('exposure');
    exposure.value = params.get('exposure') ?? (typeof bake.exposure === 'number' ? bake.exposure : 0);
    const mode = document.getElementById('mode');
    if (params.get('mode') === 'radiance' && radiance) mode.value = 'radiance';
    if (!radiance) mode.querySelector('option[value=radiance]').disabled = true;
    mode.addEventListener('change', colour);
    exposure.addEventListener('input', colour);
    document.getElementById('reset').addEventListener('click', reset);
    window.addEventListener('resize', size);
    size();
    colour();
    render();
    const gl = renderer.getContext();
    if (gl.isContextLost()) fail('the WebGL context is lost');
    if (!errors.length) {
      document.title = 'ready';
      document.body.dataset.status = 'ready';
    }
  } catch (e) {
    fail(e.message || e);
  }
}, undefined, (e) => fail(`cannot load ${file}: ${e.message || e}`));

// The 3D viewer of a `xface compare` report: each deformer's glb side by side, playing in
// sync with a time slider, one orbit for all, and a toggle that colours each face by its
// distance from the reference deformer's at the current time.
//
// The report opens from the file system, where browsers refuse module scripts and fetch():
// this file is bundled with three.js into one classic script (`npm run build-viewer` in
// tests/gltf), and the models come as base64 in `models.js` (window.XFACE_VIEWER).
import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

const data = window.XFACE_VIEWER;
const root = document.getElementById('xface-viewer');
const status = document.getElementById('xface-viewer-status');

function bytes(base64) {
  const text = atob(base64);
  const out = new Uint8Array(text.length);
  for (let i = 0; i < text.length; i++) out[i] = text.charCodeAt(i);
  return out.buffer;
}

function parse(model) {
  return new Promise((resolve, reject) =>
    new GLTFLoader().parse(bytes(model.glb), '', resolve, reject));
}

// A mesh's vertex positions at the current morph weights, in the mesh's own frame.
function morphed(mesh) {
  const geometry = mesh.geometry;
  const base = geometry.attributes.position.array;
  const out = Float32Array.from(base);
  const targets = geometry.morphAttributes.position || [];
  const weights = mesh.morphTargetInfluences || [];
  const relative = geometry.morphTargetsRelative;
  targets.forEach((target, t) => {
    const w = weights[t];
    if (!w) return;
    const d = target.array;
    for (let i = 0; i < out.length; i++) out[i] += w * (relative ? d[i] : d[i] - base[i]);
  });
  return out;
}

// Blue (none) to yellow (the largest), as the contact sheet's heat map.
function heat(t, colour) {
  const s = Math.min(1, Math.max(0, t));
  colour.setRGB(0.1 + 0.9 * s, 0.15 + 0.75 * s, 0.5 - 0.4 * s);
}

async function main() {
  const width = Math.min(480, Math.max(200, Math.floor((root.clientWidth - 8 * data.models.length) / data.models.length)));
  const height = width;
  const panels = [];
  for (const model of data.models) {
    const gltf = await parse(model);
    const panel = document.createElement('figure');
    panel.className = 'xface-panel';
    const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    renderer.setPixelRatio(1);
    renderer.setSize(width, height);
    renderer.setClearColor(0x26282e);
    panel.appendChild(renderer.domElement);
    const caption = document.createElement('figcaption');
    caption.textContent = model.label + (model.label === data.reference ? ' (reference)' : '');
    panel.appendChild(caption);
    root.appendChild(panel);
    const scene = new THREE.Scene();
    scene.add(new THREE.HemisphereLight(0xffffff, 0x404040, 1.6));
    const light = new THREE.DirectionalLight(0xffffff, 1.8);
    light.position.set(0.4, 0.6, 1);
    scene.add(light);
    // The model is moved to the origin below: a head a few units across standing far from
    // the origin (the MakeHuman head, in decimetres, is at y = 7) was not drawn at all.
    const holder = new THREE.Group();
    holder.add(gltf.scene);
    scene.add(holder);
    const mixer = new THREE.AnimationMixer(gltf.scene);
    gltf.animations.forEach((clip) => mixer.clipAction(clip).play());
    const meshes = [];
    gltf.scene.traverse((o) => { if (o.isMesh) meshes.push(o); });
    panels.push({ model, renderer, scene, holder, mixer, meshes, originals: new Map() });
  }
  // One camera and one orbit for every panel: the first panel's canvas steers it.
  const bounds = () => {
    panels[0].scene.updateMatrixWorld(true);
    return new THREE.Box3().setFromObject(panels[0].scene);
  };
  const offset = bounds().getCenter(new THREE.Vector3()).negate();
  panels.forEach((p) => p.holder.position.copy(offset));
  const box = bounds();
  const centre = box.getCenter(new THREE.Vector3());
  const radius = box.getSize(new THREE.Vector3()).length() / 2;
  const camera = new THREE.PerspectiveCamera(30, 1, radius / 100, radius * 100);
  camera.position.copy(centre).add(new THREE.Vector3(0, 0, radius * 2.4));
  const controls = new OrbitControls(camera, panels[0].renderer.domElement);
  controls.target.copy(centre);
  controls.update();
  panels.slice(1).forEach((p) => {
    const mirror = new OrbitControls(camera, p.renderer.domElement);
    mirror.target = controls.target;
    mirror.addEventListener('change', draw);
  });
  controls.addEventListener('change', draw);

  const slider = document.getElementById('xface-viewer-time');
  const label = document.getElementById('xface-viewer-clock');
  const toggle = document.getElementById('xface-viewer-heat');
  const play = document.getElementById('xface-viewer-play');
  const duration = (data.frames - 1) / data.fps;
  slider.max = String(data.frames - 1);

  function colourByDifference() {
    const reference = panels.find((p) => p.model.label === data.reference) || panels[0];
    const positions = panels.map((p) => p.meshes.map(morphed));
    const r = panels.indexOf(reference);
    const distances = panels.map((p, i) => p.meshes.map((mesh, m) => {
      const a = positions[i][m], b = positions[r][m];
      const out = new Float32Array(a.length / 3);
      for (let v = 0; v < out.length; v++) {
        out[v] = Math.hypot(a[3 * v] - b[3 * v], a[3 * v + 1] - b[3 * v + 1], a[3 * v + 2] - b[3 * v + 2]);
      }
      return out;
    }));
    let largest = 0;
    distances.flat().forEach((d) => d.forEach((x) => { largest = Math.max(largest, x); }));
    const colour = new THREE.Color();
    panels.forEach((p, i) => p.meshes.forEach((mesh, m) => {
      const attribute = mesh.geometry.attributes.color;
      if (!attribute) return;
      if (!p.originals.has(mesh)) p.originals.set(mesh, Float32Array.from(attribute.array));
      const d = distances[i][m];
      for (let v = 0; v < d.length; v++) {
        heat(largest > 0 ? d[v] / largest : 0, colour);
        attribute.setXYZ(v, colour.r, colour.g, colour.b);
      }
      attribute.needsUpdate = true;
    }));
    document.getElementById('xface-viewer-scale').textContent =
      `yellow: ${largest.toPrecision(3)} mesh units from ${data.reference}`;
  }

  function restoreColours() {
    panels.forEach((p) => p.originals.forEach((original, mesh) => {
      mesh.geometry.attributes.color.array.set(original);
      mesh.geometry.attributes.color.needsUpdate = true;
    }));
    document.getElementById('xface-viewer-scale').textContent = '';
  }

  function draw() {
    panels.forEach((p) => p.renderer.render(p.scene, camera));
  }

  function seek(frame) {
    const time = Math.min(duration, frame / data.fps);
    panels.forEach((p) => p.mixer.setTime(time));
    if (toggle.checked) colourByDifference();
    label.textContent = `frame ${frame}, ${time.toFixed(2)} s`;
    draw();
  }

  slider.addEventListener('input', () => seek(Number(slider.value)));
  toggle.addEventListener('change', () => {
    if (toggle.checked) colourByDifference(); else restoreColours();
    draw();
  });
  let playing = null;
  play.addEventListener('click', () => {
    if (playing) { cancelAnimationFrame(playing); playing = null; play.textContent = 'play'; return; }
    play.textContent = 'pause';
    const start = performance.now() - (Number(slider.value) / data.fps) * 1000;
    const step = (now) => {
      const frame = Math.floor(((now - start) / 1000) * data.fps);
      if (frame >= data.frames) { playing = null; play.textContent = 'play'; return; }
      slider.value = String(frame);
      seek(frame);
      playing = requestAnimationFrame(step);
    };
    playing = requestAnimationFrame(step);
  });
  // `#t=SECONDS` opens the viewer at that time, `#heat` with the heat map on.
  const hash = new URLSearchParams(location.hash.slice(1));
  if (hash.has('heat')) toggle.checked = true;
  const frame = hash.has('t') ? Math.round(Number(hash.get('t')) * data.fps) : 0;
  slider.value = String(Math.max(0, Math.min(data.frames - 1, frame)));
  seek(Number(slider.value));
  status.textContent = `${panels.length} models loaded`;
  // Where each panel is on the page, for tests that look at a screenshot.
  status.dataset.panels = panels.map((p) => {
    const r = p.renderer.domElement.getBoundingClientRect();
    return [r.left, r.top + window.scrollY, r.width, r.height].map(Math.round).join(',');
  }).join(';');
  status.dataset.loaded = String(panels.length);
}

main().catch((error) => {
  status.textContent = `the viewer failed: ${error}`;
  status.dataset.error = String(error);
});

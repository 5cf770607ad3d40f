// The 3-D view of one snapshot of a run (the paper's Fig. 6 for any sample): every
// body as its convex core polyhedron, optionally pushed out by the rounding radius
// along the vertex normals (a close approximation of the spheropolyhedron), one
// InstancedMesh per shape, coloured per instance by cluster, by intact/broken
// cluster or by fragment. World z is up (gravity -z, the mould's axis). The walls
// (plates, mould) are drawn as the engine recorded them at each state (result.h5
// /walls, the same surfaces result.xdmf shows), translucent, and can be hidden.

import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { getJson } from './api.js';
import { fill, fmt, h } from './dom.js';

// A distinct colour per id: golden-ratio hues, two lightness bands.
function hashedColour(id, out) {
  const k = Number(id) >>> 0;
  const x = Math.imul(k ^ (k >>> 16), 0x45d9f3b) >>> 0;
  const hue = ((k * 0.618033988749895) % 1 + (x % 1000) / 1e5) % 1;
  return out.setHSL(hue, 0.62, (x >> 10) & 1 ? 0.5 : 0.62);
}
const WALL_COLOURS = { plane: '#6d7f8f', cylinder: '#8aa0b4' };
const INTACT = new THREE.Color('#9fb7c9');
const BROKEN = new THREE.Color('#e0542c');

// The triangles of a convex polyhedron (faces CCW from outside, fan-triangulated),
// each vertex moved out by `inflate` along the mean normal of its faces.
export function polyhedronGeometry(shape, inflate) {
  const V = [];
  for (let i = 0; i < shape.vertices.length; i += 3) V.push(new THREE.Vector3(shape.vertices[i], shape.vertices[i + 1], shape.vertices[i + 2]));
  if (!shape.faces.length) {
    const g = new THREE.SphereGeometry(Math.max(shape.radius, 1e-6), 16, 12);
    if (V[0]) g.translate(V[0].x, V[0].y, V[0].z);
    return g;
  }
  const normals = V.map(() => new THREE.Vector3());
  const faceNormal = (f) => {
    const n = new THREE.Vector3();
    for (let i = 0; i < f.length; i++) {
      const a = V[f[i]], b = V[f[(i + 1) % f.length]];
      n.x += (a.y - b.y) * (a.z + b.z);
      n.y += (a.z - b.z) * (a.x + b.x);
      n.z += (a.x - b.x) * (a.y + b.y);
    }
    return n.normalize(); // Newell's method: robust for any planar polygon
  };
  for (const f of shape.faces) {
    const n = faceNormal(f);
    for (const i of f) normals[i].add(n);
  }
  const P = V.map((v, i) => v.clone().addScaledVector(normals[i].normalize(), inflate));
  const pos = [];
  for (const f of shape.faces)
    for (let i = 1; i + 1 < f.length; i++) for (const j of [f[0], f[i], f[i + 1]]) pos.push(P[j].x, P[j].y, P[j].z);
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.Float32BufferAttribute(pos, 3));
  g.computeVertexNormals(); // non-indexed: flat faces
  return g;
}

export class SnapshotView {
  // host: the element to fill; run: the run JSON; onStatus(text).
  constructor(host, run) {
    this.host = host;
    this.run = run;
    this.mode = 'cluster';
    this.inflate = true;
    this.snapshot = null;
    this.meshes = [];
    this.wallMeshes = [];
    this.showWalls = true;
    this.disposed = false;
  }

  async start(initial) {
    const id = this.run.id;
    const [shapes, list] = await Promise.all([getJson(`/runs/${id}/shapes`), getJson(`/runs/${id}/snapshots`)]);
    this.shapes = shapes;
    this.list = list.snapshots;
    if (!this.list.length) {
      fill(this.host, h('p', { class: 'muted' }, 'This run recorded no snapshot (output.snapshot_every = 0) and no final state.'));
      return;
    }
    this.buildUi();
    if (!this.initRenderer()) return;
    this.buildMeshes();
    let k = this.list.findIndex((s) => String(s.index) === String(initial));
    if (k < 0) k = this.list.length - 1;
    this.slider.value = String(k);
    await this.show(k, true);
  }

  buildUi() {
    this.canvasBox = h('div', { class: 'view3d-canvas' });
    this.slider = h('input', { type: 'range', min: 0, max: this.list.length - 1, step: 1, value: 0, id: 'snapshot-slider', 'aria-label': 'snapshot' });
    this.label = h('span', { class: 'snapshot-label' });
    this.stats = h('span', { class: 'muted' });
    const modeSel = h(
      'select',
      { id: 'colour-mode', 'aria-label': 'colour by' },
      h('option', { value: 'cluster' }, 'colour by cluster'),
      h('option', { value: 'broken' }, 'intact / broken cluster'),
      h('option', { value: 'fragment' }, 'colour by fragment'),
    );
    modeSel.addEventListener('change', () => {
      this.mode = modeSel.value;
      this.colour();
    });
    const inflateBox = h('input', { type: 'checkbox', id: 'inflate', checked: true });
    inflateBox.addEventListener('change', () => {
      this.inflate = inflateBox.checked;
      this.buildMeshes();
      this.place();
    });
    const wallsBox = h('input', { type: 'checkbox', id: 'show-walls', checked: true });
    wallsBox.addEventListener('change', () => {
      this.showWalls = wallsBox.checked;
      this.placeWalls();
      this.render();
    });
    this.playBtn = h('button', { type: 'button' }, '▶ play');
    this.playBtn.addEventListener('click', () => this.togglePlay());
    let pending = null;
    this.slider.addEventListener('input', () => {
      clearTimeout(pending);
      pending = setTimeout(() => this.show(Number(this.slider.value)), 60);
    });
    fill(this.host, 
      h(
        'div',
        { class: 'view3d-controls' },
        h('label', { for: 'snapshot-slider' }, 'snapshot '),
        this.slider,
        this.label,
        this.playBtn,
        modeSel,
        h('label', {}, inflateBox, ' rounded (core + r)'),
        h('label', {}, wallsBox, ' walls'),
        this.stats,
      ),
      this.canvasBox,
      h('p', { class: 'muted legend' }, 'Drag to rotate, scroll to zoom, right-drag to pan. Intact clusters ',
        h('span', { class: 'swatch', style: 'background:#9fb7c9' }), ', broken ', h('span', { class: 'swatch', style: 'background:#e0542c' }),
        ' in the intact/broken colouring (a cluster is broken when one of its bonds is).'),
    );
  }

  initRenderer() {
    try {
      this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    } catch (e) {
      fill(this.canvasBox, h('p', { class: 'error' }, `WebGL is not available in this browser: ${e.message}`));
      return false;
    }
    this.renderer.setPixelRatio(Math.min(2, window.devicePixelRatio || 1));
    this.renderer.setClearColor('#f4f6f8');
    this.canvasBox.append(this.renderer.domElement);
    this.renderer.domElement.id = 'view3d';
    this.scene = new THREE.Scene();
    this.scene.add(new THREE.HemisphereLight('#ffffff', '#667788', 1.6));
    const sun = new THREE.DirectionalLight('#ffffff', 1.6);
    sun.position.set(1, -1.5, 2);
    this.scene.add(sun);
    this.camera = new THREE.PerspectiveCamera(40, 1, 1e-4, 100);
    this.camera.up.set(0, 0, 1);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.addEventListener('change', () => this.render());
    this.resizeObs = new ResizeObserver(() => this.fitSize());
    this.resizeObs.observe(this.canvasBox);
    this.fitSize();
    return true;
  }

  fitSize() {
    const w = Math.max(200, this.canvasBox.clientWidth);
    const hgt = Math.max(300, Math.min(720, Math.round(w * 0.62)));
    this.renderer.setSize(w, hgt);
    this.camera.aspect = w / hgt;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  buildMeshes() {
    for (const m of this.meshes) {
      this.scene.remove(m.mesh);
      m.mesh.geometry.dispose();
      m.mesh.material.dispose();
    }
    const byShape = new Map();
    this.shapes.body_shape.forEach((s, body) => {
      if (!byShape.has(s)) byShape.set(s, []);
      byShape.get(s).push(body);
    });
    this.meshes = [...byShape].map(([s, bodies]) => {
      const shape = this.shapes.shapes[s];
      const geom = polyhedronGeometry(shape, this.inflate ? shape.radius : 0);
      const mat = new THREE.MeshLambertMaterial({ color: '#ffffff' });
      const mesh = new THREE.InstancedMesh(geom, mat, bodies.length);
      mesh.instanceMatrix.setUsage(THREE.DynamicDrawUsage);
      this.scene.add(mesh);
      return { mesh, bodies };
    });
  }

  async show(k, first = false) {
    this.k = k;
    const entry = this.list[k];
    this.label.textContent = `${entry.index === 'final' ? 'final' : `#${entry.index}`} · t = ${fmt(entry.time, 4)} s · step ${entry.step}`;
    const snap = await getJson(`/runs/${this.run.id}/snapshots/${entry.index}`);
    if (this.disposed || this.k !== k) return;
    this.snapshot = snap;
    this.place();
    this.placeWalls();
    if (first) this.frame();
    this.stats.textContent = `${snap.bodies} bodies · ${snap.clusters} clusters · ${snap.clusters_broken} broken`;
    this.render();
    const c = this.renderer.domElement;
    c.dataset.snapshot = String(entry.index);
    c.dataset.bodies = String(snap.bodies);
    this.host.dispatchEvent(new CustomEvent('snapshot-shown', { detail: entry }));
  }

  place() {
    const s = this.snapshot;
    if (!s) return;
    const m4 = new THREE.Matrix4(), q = new THREE.Quaternion(), p = new THREE.Vector3(), one = new THREE.Vector3(1, 1, 1);
    for (const { mesh, bodies } of this.meshes) {
      bodies.forEach((b, i) => {
        p.set(s.position[3 * b], s.position[3 * b + 1], s.position[3 * b + 2]);
        q.set(s.orientation[4 * b + 1], s.orientation[4 * b + 2], s.orientation[4 * b + 3], s.orientation[4 * b]);
        mesh.setMatrixAt(i, m4.compose(p, q, one));
      });
      mesh.instanceMatrix.needsUpdate = true;
      mesh.computeBoundingSphere();
    }
    this.colour();
  }

  // The walls of this state: one translucent mesh per wall, from the points and
  // triangles the engine recorded (null for results written before /walls).
  placeWalls() {
    for (const m of this.wallMeshes) {
      this.scene.remove(m);
      m.geometry.dispose();
      m.material.dispose();
    }
    this.wallMeshes = [];
    const w = this.snapshot?.walls;
    const c = this.renderer.domElement;
    if (!w || !this.showWalls) {
      c.dataset.walls = '0';
      return;
    }
    w.names.forEach((name, k) => {
      const index = [];
      for (let t = 0; t < w.triangles.length; t += 3)
        if (w.point_wall[w.triangles[t]] === k) index.push(w.triangles[t], w.triangles[t + 1], w.triangles[t + 2]);
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.Float32BufferAttribute(w.points, 3));
      g.setIndex(index);
      g.computeVertexNormals();
      const cyl = w.kind[k] === 'cylinder';
      const mat = new THREE.MeshLambertMaterial({
        color: WALL_COLOURS[w.kind[k]] || '#777777', transparent: true, opacity: cyl ? 0.16 : 0.4,
        side: THREE.DoubleSide, depthWrite: false,
      });
      const mesh = new THREE.Mesh(g, mat);
      mesh.name = `wall ${name}`;
      mesh.renderOrder = 1; // after the bodies: they show through
      this.scene.add(mesh);
      this.wallMeshes.push(mesh);
    });
    c.dataset.walls = String(this.wallMeshes.length);
  }

  colour() {
    const s = this.snapshot;
    if (!s) return;
    const c = new THREE.Color();
    for (const { mesh, bodies } of this.meshes) {
      bodies.forEach((b, i) => {
        if (this.mode === 'broken') c.copy(s.broken[b] ? BROKEN : INTACT);
        else if (this.mode === 'fragment') hashedColour(s.fragment[b] + 7919, c);
        else hashedColour(s.cluster[b] >= 0 ? s.cluster[b] : b + 100003, c);
        mesh.setColorAt(i, c);
      });
      if (mesh.instanceColor) mesh.instanceColor.needsUpdate = true;
    }
    this.render();
  }

  // Camera on the bodies' bounding box, looking slightly down, z up.
  frame() {
    const box = new THREE.Box3();
    const p = new THREE.Vector3();
    const pos = this.snapshot.position;
    for (let i = 0; i < pos.length; i += 3) box.expandByPoint(p.set(pos[i], pos[i + 1], pos[i + 2]));
    const r = Math.max(...this.shapes.shapes.map((sh) => extent(sh)));
    box.expandByScalar(r);
    const centre = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3()).length();
    const dist = (size / 2 / Math.tan((this.camera.fov * Math.PI) / 360)) * 0.8;
    this.camera.position.copy(centre).add(new THREE.Vector3(0.9, -1.6, 0.9).normalize().multiplyScalar(dist));
    this.camera.near = dist / 100;
    this.camera.far = dist * 10;
    this.camera.updateProjectionMatrix();
    this.controls.target.copy(centre);
    this.controls.update();
    if (!this.grid) {
      this.grid = new THREE.GridHelper(size, 20, '#b8c2cc', '#dde3e8');
      this.grid.rotation.x = Math.PI / 2;
      this.grid.position.set(centre.x, centre.y, box.min.z);
      this.scene.add(this.grid);
    }
  }

  togglePlay() {
    if (this.timer) {
      clearInterval(this.timer);
      this.timer = null;
      this.playBtn.textContent = '▶ play';
      return;
    }
    this.playBtn.textContent = '❚❚ pause';
    let busy = false;
    this.timer = setInterval(async () => {
      if (busy) return;
      busy = true;
      const k = (this.k + 1) % this.list.length;
      this.slider.value = String(k);
      try {
        await this.show(k);
      } finally {
        busy = false;
      }
    }, 400);
  }

  render() {
    if (this.renderer && !this.disposed) this.renderer.render(this.scene, this.camera);
  }

  dispose() {
    this.disposed = true;
    clearInterval(this.timer);
    this.resizeObs?.disconnect();
    this.controls?.dispose();
    for (const m of this.meshes) {
      m.mesh.geometry.dispose();
      m.mesh.material.dispose();
    }
    for (const m of this.wallMeshes) {
      m.geometry.dispose();
      m.material.dispose();
    }
    this.renderer?.dispose();
  }
}

// Half the largest extent of a shape's core plus its rounding radius (m).
function extent(sh) {
  let m = 0;
  for (let i = 0; i < sh.vertices.length; i += 3) m = Math.max(m, Math.hypot(sh.vertices[i], sh.vertices[i + 1], sh.vertices[i + 2]));
  return m + sh.radius;
}

// The report's 3D replay (jaw_tasks/analysis/replay3d.py): three.js from the page, one view per run.
// Every view is drawn on demand (a frame, a camera move) and exposes, for tests and users,
// window.jawReplays[label] = {nFrames, setFrame(k), project([x, y, z]) -> {x, y} canvas pixels}.
const text = (id) => document.getElementById(id).textContent;
const moduleUrl = (source) => URL.createObjectURL(new Blob([source], { type: 'text/javascript' }));
const threeUrl = moduleUrl(text('jaw-three-js'));
const THREE = await import(threeUrl);
const { OrbitControls } = await import(moduleUrl(text('jaw-orbit-js').replace("from 'three'", `from '${threeUrl}'`)));
const meshes = JSON.parse(text('jaw-replay-meshes'));

const REST = new THREE.Color(0.85, 0.85, 0.85);
const ACTIVE = new THREE.Color(1.0, 0.0, 0.0);
const UP = new THREE.Vector3(0, 1, 0);
const MUSCLE_RADIUS_M = 0.0012;
const MIN_ARROW_N = 0.5;
const MIN_ARROW_M = 0.006;
const HEAD_M = 0.004;

// A force arrow (shaft and head along +y from the group's origin), drawn over the meshes: a force acts
// at a point inside them.
function arrow(color) {
  const material = new THREE.MeshBasicMaterial({ color, depthTest: false, transparent: true });
  const shaft = new THREE.Mesh(new THREE.CylinderGeometry(0.0006, 0.0006, 1, 8), material);
  const head = new THREE.Mesh(new THREE.ConeGeometry(0.002, HEAD_M, 12), material);
  shaft.renderOrder = head.renderOrder = 10;
  const group = new THREE.Group();
  group.add(shaft, head);
  return { group, shaft, head };
}

function geometry(mesh) {
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.Float32BufferAttribute(mesh.vertices_m, 3));
  g.setIndex(mesh.triangles);
  g.computeVertexNormals();
  return g;
}

function path(points, material) {
  const line = new THREE.Line(new THREE.BufferGeometry().setFromPoints(points.map((p) => new THREE.Vector3(...p))),
    material);
  line.computeLineDistances();
  return line;
}

class Replay {
  constructor(element, data) {
    this.data = data;
    this.canvas = element.querySelector('canvas');
    this.slider = element.querySelector('input');
    this.button = element.querySelector('button');
    this.speed = element.querySelector('select');
    this.label = element.querySelector('output');
    this.nFrames = data.t_s.length;
    this.slider.max = String(this.nFrames - 1);
    this.renderer = new THREE.WebGLRenderer({ canvas: this.canvas, antialias: true, preserveDrawingBuffer: true });
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0.97, 0.97, 0.97);
    this.camera = new THREE.PerspectiveCamera(30, this.canvas.width / this.canvas.height, 0.005, 3);
    this.camera.up.set(0, 0, 1);
    this.camera.add(new THREE.DirectionalLight(0xffffff, 2.2));
    this.scene.add(this.camera, new THREE.AmbientLight(0xffffff, 0.9));
    const skull = new THREE.MeshLambertMaterial({ color: 0xd8d8d4, side: THREE.DoubleSide, transparent: true,
      opacity: 0.55, depthWrite: false });
    for (const mesh of meshes.skull) this.scene.add(new THREE.Mesh(geometry(mesh), skull));
    this.fragment = new THREE.Mesh(geometry(meshes.fragment),
      new THREE.MeshLambertMaterial({ color: 0xedd19e, side: THREE.DoubleSide }));
    this.scene.add(this.fragment);
    const rod = new THREE.CylinderGeometry(MUSCLE_RADIUS_M, MUSCLE_RADIUS_M, 1, 8);
    this.muscles = data.line_names.map(() => {
      const m = new THREE.Mesh(rod, new THREE.MeshBasicMaterial({ color: REST }));
      this.scene.add(m);
      return m;
    });
    this.scene.add(path(data.target_incisor_m, new THREE.LineDashedMaterial({ color: 0x1a9e3a, dashSize: 0.001, gapSize: 0.0007 })));
    this.scene.add(path(data.incisor_m, new THREE.LineBasicMaterial({ color: 0x1f5fd6 })));
    this.target = new THREE.Mesh(new THREE.SphereGeometry(0.0012, 12, 8), new THREE.MeshBasicMaterial({ color: 0x1a9e3a }));
    this.scene.add(this.target);
    if (data.bite_plane) {
      const plane = new THREE.Mesh(new THREE.PlaneGeometry(0.03, 0.03),
        new THREE.MeshBasicMaterial({ color: 0xff8c00, transparent: true, opacity: 0.35, side: THREE.DoubleSide }));
      plane.position.set(...data.bite_plane.point_m);
      plane.quaternion.setFromUnitVectors(new THREE.Vector3(0, 0, 1), new THREE.Vector3(...data.bite_plane.normal));
      this.scene.add(plane);
    }
    this.arrows = data.constraint_names.map(() => {
      const a = arrow(0xe03000);
      this.scene.add(a.group);
      return a;
    });
    const [x0, y0, z0] = data.incisor_m[0];
    this.controls = new OrbitControls(this.camera, this.canvas);
    this.controls.target.set(x0, y0 + 0.045, z0 + 0.02);
    this.camera.position.set(x0 - 0.30, y0 - 0.13, z0 + 0.06);
    this.controls.update();
    this.controls.addEventListener('change', () => this.render());
    this.slider.addEventListener('input', () => this.setFrame(Number(this.slider.value)));
    this.button.addEventListener('click', () => (this.playing ? this.stop() : this.play()));
    this.setFrame(0);
  }

  setFrame(k) {
    const d = this.data;
    this.frame = Math.max(0, Math.min(this.nFrames - 1, Math.round(k)));
    const i = this.frame;
    this.fragment.position.set(...d.p_m[i]);
    this.fragment.quaternion.set(...d.quaternion_xyzw[i]);
    this.muscles.forEach((m, j) => {
      const a = new THREE.Vector3(...d.muscle_jaw_m[i][j]);
      const b = new THREE.Vector3(...d.muscle_fixed_m[j]);
      const axis = b.clone().sub(a);
      m.position.copy(a).addScaledVector(axis, 0.5);
      m.scale.set(1, axis.length(), 1);
      m.quaternion.setFromUnitVectors(UP, axis.normalize());
      m.material.color.copy(REST).lerp(ACTIVE, Math.min(1, Math.max(0, d.muscle_activation[i][j])));
    });
    this.target.position.set(...d.target_incisor_m[i]);
    this.arrows.forEach((a, c) => {
      const f = new THREE.Vector3(...d.force_N[i][c]);
      const n = f.length();
      a.group.visible = n >= MIN_ARROW_N;
      if (!a.group.visible) return;
      // pushing on the jaw: the head ends at the constrained point
      const length = Math.max(n * d.arrow_m_per_N, MIN_ARROW_M);
      f.divideScalar(n);
      a.group.position.set(...d.force_point_m[i][c]).addScaledVector(f, -length);
      a.group.quaternion.setFromUnitVectors(UP, f);
      a.shaft.scale.set(1, length - HEAD_M, 1);
      a.shaft.position.set(0, (length - HEAD_M) / 2, 0);
      a.head.position.set(0, length - HEAD_M / 2, 0);
    });
    this.slider.value = String(i);
    this.label.value = `t = ${d.t_s[i].toFixed(3)} s`;
    this.render();
  }

  render() {
    this.renderer.render(this.scene, this.camera);
  }

  play() {
    this.playing = true;
    this.button.textContent = 'pause';
    if (this.frame >= this.nFrames - 1) this.setFrame(0);
    const t0 = this.data.t_s[this.frame];
    const start = performance.now();
    const tick = () => {
      if (!this.playing) return;
      const t = t0 + ((performance.now() - start) / 1000) * Number(this.speed.value);
      let k = this.frame;
      while (k < this.nFrames - 1 && this.data.t_s[k + 1] <= t) k += 1;
      this.setFrame(k);
      if (k >= this.nFrames - 1) this.stop();
      else requestAnimationFrame(tick);
    };
    requestAnimationFrame(tick);
  }

  stop() {
    this.playing = false;
    this.button.textContent = 'play';
  }

  project(point) {
    const v = new THREE.Vector3(...point).project(this.camera);
    return { x: ((v.x + 1) / 2) * this.canvas.width, y: ((1 - v.y) / 2) * this.canvas.height };
  }
}

window.jawReplays = {};
for (const element of document.querySelectorAll('.jaw-replay')) {
  window.jawReplays[element.dataset.run] = new Replay(element, JSON.parse(text(element.dataset.source)));
}
window.jawReplayReady = true;

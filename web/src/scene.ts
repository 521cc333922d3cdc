// The 3-D view of a mission (three.js, z up like the inertial frame E): each quadrotor as
// an instanced X-frame with a heading nose, its trail, the leader's reference path, and
// ghost markers on the followers' formation slots, the highlighted agents (the one chosen in
// the view, pairs closer than the minimum separation, agents whose safety filter is engaged
// and the neighbours they give way to) and the mission's geofence box. Instanced meshes and one shared trail
// buffer (trails.ts) keep 200 agents at a handful of draw calls; the label layer (DOM) is
// skipped while labels are off; rendering happens only on demand (a telemetry or replay
// frame, the camera, a resize, the selection), at most ~30 frames per second, and only while
// visible. On a software WebGL (SwiftShader) a crowd is drawn at most every
// SOFT_CROWD_INTERVAL_MS and at SOFT_CROWD_PIXEL_RATIO: there every drawn frame is CPU work that
// holds up the page's next frame (docs/benchmarks.md "Web UI: 200 agents, replayed").

import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { CSS2DObject, CSS2DRenderer } from 'three/examples/jsm/renderers/CSS2DRenderer.js';
import { mergeGeometries } from 'three/examples/jsm/utils/BufferGeometryUtils.js';
import { MAX_AGENTS, formationSlots, leaderId, missionDuration, slotWorld, type JsonObject, type Slot, type Vec3 } from './mission';
import { samplePath } from './trajectory';
import type { AgentTelemetry, Frame } from './telemetry';
import { agentColor } from './dom';
import { TrailSet } from './trails';
import { boxEdges, geofenceOf, type Geofence } from './avoidance';

/** Ring and line colours: the selected agent, too-close pairs, engaged safety filters, the fence. */
const WHITE = 0xffffff;
const RED = 0xff3b30;
const AMBER = 0xffa51f;
const FENCE = 0x3fb8c9;

/** Trail segments per agent: long for a few agents, short in a crowd (readable, bounded). */
const TRAIL_POINTS = 600;
const CROWD = 16;
function trailLength(agents: number): number {
  return agents > LOD_ABOVE ? 40 : agents > CROWD ? TRAIL_POINTS / 6 : TRAIL_POINTS;
}
/** Drawn size of a quadrotor: larger than life (0.45 m) so that it reads at swarm scale. */
const QUAD_SCALE = 1.6;

function quadGeometry(): THREE.BufferGeometry {
  const arm = 0.23;
  const parts: THREE.BufferGeometry[] = [];
  for (const a of [Math.PI / 4, -Math.PI / 4]) {
    const g = new THREE.BoxGeometry(2 * arm, 0.025, 0.02);
    g.rotateZ(a);
    parts.push(g);
  }
  for (const [x, y] of [[1, 1], [1, -1], [-1, 1], [-1, -1]]) {
    const g = new THREE.CylinderGeometry(0.07, 0.07, 0.012, 10);
    g.rotateX(Math.PI / 2);
    g.translate((x * arm) / Math.SQRT2, (y * arm) / Math.SQRT2, 0.012);
    parts.push(g);
  }
  const body = new THREE.BoxGeometry(0.09, 0.07, 0.04);
  parts.push(body);
  return mergeGeometries(parts)!;
}

/**
 * The same X-frame for a crowd (more than LOD_ABOVE agents): flat arms and hexagonal rotor
 * discs, about a sixth of the vertices. On a software WebGL (SwiftShader) the quadrotors'
 * vertices are most of a 200-agent frame (tests/browser/bench_ui_replay.mjs).
 */
function crowdQuadGeometry(): THREE.BufferGeometry {
  const arm = 0.23;
  const parts: THREE.BufferGeometry[] = [];
  for (const a of [Math.PI / 4, -Math.PI / 4]) {
    const g = new THREE.PlaneGeometry(2 * arm, 0.03);
    g.rotateZ(a);
    parts.push(g);
  }
  for (const [x, y] of [[1, 1], [1, -1], [-1, 1], [-1, -1]]) {
    const g = new THREE.CircleGeometry(0.07, 6);
    g.translate((x * arm) / Math.SQRT2, (y * arm) / Math.SQRT2, 0.012);
    parts.push(g);
  }
  parts.push(new THREE.BoxGeometry(0.09, 0.07, 0.04));
  return mergeGeometries(parts)!;
}

const LOD_ABOVE = 50;
/** Shortest interval between drawn frames [ms]: normally, and for a crowd on software WebGL. */
const RENDER_INTERVAL_MS = 33;
const SOFT_CROWD_INTERVAL_MS = 80;
/** Pixel ratio of a crowd on software WebGL (the canvas is scaled up by CSS). */
const SOFT_CROWD_PIXEL_RATIO = 0.75;

function noseGeometry(segments = 8): THREE.BufferGeometry {
  const g = new THREE.ConeGeometry(0.045, 0.16, segments);
  g.rotateZ(-Math.PI / 2); // cone axis +y -> +x (the body's forward axis)
  g.translate(0.12, 0, 0.01);
  return g;
}

/** True for a CPU WebGL implementation (SwiftShader, llvmpipe): antialiasing off there. */
function softwareWebGL(): boolean {
  try {
    const gl = document.createElement('canvas').getContext('webgl2') as WebGL2RenderingContext | null;
    if (!gl) return false;
    const ext = gl.getExtension('WEBGL_debug_renderer_info');
    const name = String(ext ? gl.getParameter(ext.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER));
    gl.getExtension('WEBGL_lose_context')?.loseContext();
    return /swiftshader|llvmpipe|software/i.test(name);
  } catch {
    return false;
  }
}

/** A pair of agents closer than the minimum separation (the server's `separation` event). */
export interface SeparationPair {
  a: number;
  b: number;
  distance_m: number;
  limit_m: number;
  t_s: number;
}

export interface SceneDebug {
  agents: { id: number; p: Vec3; yaw: number }[];
  frames: number;
  trailPoints: Record<number, number>;
  ghosts: number;
  pathPoints: number;
  renders: number;
  /** Draw calls of the last frame (renderer.info). */
  drawCalls: number;
  /** The highlighted agent (-1: none) and the pairs drawn as too close. */
  selected: number;
  separation: [number, number][];
  /** Rings drawn (selected agent + agents of too-close pairs) and pair lines' vertices. */
  rings: number;
  pairVertices: number;
  /** Agents ringed amber (their newest sample: safety_active or geofence_limited), and the
   *  vertices of the lines to the neighbours they give way to. */
  avoiding: number[];
  avoidVertices: number;
  /** The geofence box drawn (null: none) and its edges' vertices (24). */
  geofence: Geofence | null;
  fenceVertices: number;
}

export class SwarmScene {
  private renderer: THREE.WebGLRenderer | null = null;
  private labels: CSS2DRenderer;
  private scene = new THREE.Scene();
  private camera: THREE.PerspectiveCamera;
  private controls: OrbitControls | null = null;
  private quads: THREE.InstancedMesh;
  private fullGeom = quadGeometry();
  private crowdGeom = crowdQuadGeometry();
  private fullNose = noseGeometry();
  private crowdNose = noseGeometry(3);
  private noses: THREE.InstancedMesh;
  private ghosts: THREE.InstancedMesh;
  private pathLine: THREE.Line | null = null;
  private refMarker: THREE.Mesh;
  private trails: TrailSet;
  private marks: THREE.InstancedMesh;
  private pairLines: THREE.LineSegments;
  private pairs = new Map<string, SeparationPair>();
  private avoidLines: THREE.LineSegments;
  private avoidLinks: [number, number][] = [];
  private avoiding: number[] = [];
  private fence: THREE.LineSegments;
  private geofence: Geofence | null = null;
  private selected = -1;
  private labelObjs = new Map<number, CSS2DObject>();
  private index = new Map<number, number>();
  private slots = new Map<number, Slot>();
  /** The formation moves (events, or a revision in flight): the slot ghosts follow each
   *  follower's own reference instead of the mission's fixed slots. */
  private movingSlots = false;
  private leader = 0;
  private latest = new Map<number, AgentTelemetry>();
  private dirty = true;
  private lastRender = 0;
  private soft = false;
  private minInterval = RENDER_INTERVAL_MS;
  private raf = 0;
  private frames = 0;
  private renders = 0;
  private renderMs = 0;
  private follow = true;
  private showLabels = true;
  private pathPoints = 0;
  private framed = false;
  private tmp = new THREE.Object3D();
  private ro: ResizeObserver;
  readonly error: string | null = null;

  constructor(private readonly container: HTMLElement) {
    this.camera = new THREE.PerspectiveCamera(50, 1, 0.05, 5000);
    this.camera.up.set(0, 0, 1);
    this.camera.position.set(-9, -12, 9);
    try {
      const soft = softwareWebGL();
      this.soft = soft;
      this.renderer = new THREE.WebGLRenderer({ antialias: !soft, powerPreference: 'high-performance' });
      container.dataset.renderer = soft ? 'software' : 'gpu';
      this.renderer.setPixelRatio(this.pixelRatio(false));
      this.renderer.setClearColor(0x0d1117);
      container.append(this.renderer.domElement);
      this.controls = new OrbitControls(this.camera, this.renderer.domElement);
      this.controls.enableDamping = false;
      this.controls.addEventListener('change', () => {
        this.dirty = true;
      });
      this.controls.addEventListener('start', () => {
        this.follow = false;
        container.dispatchEvent(new CustomEvent('followchange', { detail: false }));
      });
    } catch (e) {
      (this as { error: string | null }).error = `WebGL is not available: ${(e as Error).message}`;
      container.append(Object.assign(document.createElement('div'), { className: 'scene-error', textContent: this.error }));
    }
    this.labels = new CSS2DRenderer();
    this.labels.domElement.className = 'scene-labels';
    container.append(this.labels.domElement);

    this.scene.add(new THREE.HemisphereLight(0xdde6ff, 0x202830, 2.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.5);
    sun.position.set(5, -8, 12);
    this.scene.add(sun);
    const grid = new THREE.GridHelper(40, 40, 0x3b4a5a, 0x222b36);
    grid.rotation.x = Math.PI / 2;
    this.scene.add(grid);
    this.scene.add(new THREE.AxesHelper(1));

    // Lambert shading and low-poly parts: cheap enough for software WebGL (SwiftShader).
    // Double-sided for the flat parts of the crowd geometry.
    const mat = new THREE.MeshLambertMaterial({ side: THREE.DoubleSide });
    this.quads = new THREE.InstancedMesh(this.fullGeom, mat, MAX_AGENTS);
    this.quads.count = 0;
    this.quads.instanceMatrix.setUsage(THREE.DynamicDrawUsage);
    this.quads.frustumCulled = false;
    this.noses = new THREE.InstancedMesh(this.fullNose, new THREE.MeshLambertMaterial({ color: 0xffffff, emissive: 0x333333 }), MAX_AGENTS);
    this.noses.count = 0;
    this.noses.frustumCulled = false;
    this.ghosts = new THREE.InstancedMesh(
      // A translucent octahedron per slot; wireframe spheres cost far more to draw.
      new THREE.OctahedronGeometry(0.17),
      new THREE.MeshBasicMaterial({ color: 0x9fb4c8, transparent: true, opacity: 0.35, depthWrite: false }),
      MAX_AGENTS,
    );
    this.ghosts.count = 0;
    this.ghosts.frustumCulled = false;
    this.refMarker = new THREE.Mesh(
      new THREE.OctahedronGeometry(0.12),
      new THREE.MeshBasicMaterial({ color: 0xffc27a, transparent: true, opacity: 0.6 }),
    );
    this.refMarker.visible = false;
    this.trails = new TrailSet(TRAIL_POINTS);
    // Rings around highlighted agents: instance 0 the selected one (white), then the agents
    // of pairs closer than the minimum separation (red), then the agents whose safety filter
    // is engaged or whom the fence holds (amber, larger).
    const ring = new THREE.TorusGeometry(0.42, 0.035, 6, 24);
    this.marks = new THREE.InstancedMesh(ring, new THREE.MeshBasicMaterial({ color: WHITE }), 2 * MAX_AGENTS);
    this.marks.count = 0;
    this.marks.frustumCulled = false;
    const pairGeom = new THREE.BufferGeometry();
    pairGeom.setAttribute('position', new THREE.BufferAttribute(new Float32Array(0), 3));
    this.pairLines = new THREE.LineSegments(pairGeom, new THREE.LineBasicMaterial({ color: RED, depthTest: false }));
    this.pairLines.frustumCulled = false;
    this.pairLines.renderOrder = 10;
    const avoidGeom = new THREE.BufferGeometry();
    avoidGeom.setAttribute('position', new THREE.BufferAttribute(new Float32Array(0), 3));
    this.avoidLines = new THREE.LineSegments(
      avoidGeom,
      new THREE.LineDashedMaterial({ color: AMBER, dashSize: 0.12, gapSize: 0.08, depthTest: false }),
    );
    avoidGeom.setDrawRange(0, 0);
    this.avoidLines.frustumCulled = false;
    this.avoidLines.renderOrder = 9;
    const fenceGeom = new THREE.BufferGeometry();
    fenceGeom.setAttribute('position', new THREE.BufferAttribute(new Float32Array(0), 3));
    this.fence = new THREE.LineSegments(fenceGeom, new THREE.LineBasicMaterial({ color: FENCE, transparent: true, opacity: 0.6 }));
    this.fence.visible = false;
    this.scene.add(this.quads, this.noses, this.ghosts, this.refMarker, this.trails.lines, this.marks, this.pairLines, this.avoidLines, this.fence);

    this.ro = new ResizeObserver(() => this.resize());
    this.ro.observe(container);
    this.resize();
    this.loop = this.loop.bind(this);
    this.raf = requestAnimationFrame(this.loop);
  }

  setFollow(on: boolean): void {
    this.follow = on;
    this.dirty = true;
  }

  setLabels(on: boolean): void {
    this.showLabels = on;
    for (const l of this.labelObjs.values()) l.visible = on;
    // Off: the layer is not rendered at all (200 hidden labels still cost DOM writes).
    this.labels.domElement.hidden = !on;
    this.dirty = true;
  }

  /** Highlights one agent (a white ring; -1: none). */
  select(id: number): void {
    this.selected = id;
    this.updateMarks();
  }

  /** Sets the pairs currently closer than the minimum separation (red line and rings). */
  setSeparation(pairs: SeparationPair[]): void {
    this.pairs = new Map(pairs.map((p) => [`${Math.min(p.a, p.b)}-${Math.max(p.a, p.b)}`, p]));
    this.updateMarks();
  }

  /** Sets the neighbours engaged agents give way to ([agent, neighbour]: amber dashed lines). */
  setAvoidance(links: [number, number][]): void {
    this.avoidLinks = links.map(([a, b]) => [a, b]);
    this.updateMarks();
  }

  /** The running mission's formation changes in flight (a revision): from now on the slot
   *  ghosts follow the followers' references (which fly the moving slots). */
  setSlotsMoving(): void {
    this.movingSlots = true;
    this.dirty = true;
  }

  /** Starts a new mission: the reference path, the slots, empty trails. */
  setMission(m: JsonObject | null): void {
    this.reset();
    if (this.pathLine) {
      this.scene.remove(this.pathLine);
      this.pathLine.geometry.dispose();
      this.pathLine = null;
    }
    this.slots = new Map((m ? formationSlots(m) : []).map((s) => [s.id, s]));
    this.movingSlots = Array.isArray(m?.events) && m.events.length > 0;
    this.leader = m ? leaderId(m) : 0;
    this.setGeofence(geofenceOf(m));
    const n = this.slots.size + 1;
    this.setCrowd(n > LOD_ABOVE);
    this.quads.geometry = n > LOD_ABOVE ? this.crowdGeom : this.fullGeom;
    this.noses.geometry = n > LOD_ABOVE ? this.crowdNose : this.fullNose;
    if (this.trails.perAgent !== trailLength(n)) this.rebuildTrails(n);
    const pts = m ? samplePath(m.trajectory, missionDuration(m)) : [];
    this.pathPoints = pts.length;
    if (pts.length) {
      const g = new THREE.BufferGeometry().setFromPoints(pts.map((p) => new THREE.Vector3(p[0], p[1], p[2])));
      this.pathLine = new THREE.Line(g, new THREE.LineDashedMaterial({ color: 0xffc27a, dashSize: 0.25, gapSize: 0.15, transparent: true, opacity: 0.7 }));
      this.pathLine.computeLineDistances();
      this.scene.add(this.pathLine);
      this.frameOn(pts);
    }
    // Agents in mission order get their colours before the first sample arrives.
    if (m) for (const id of [this.leader, ...this.slots.keys()]) this.slotOf(id);
    this.dirty = true;
  }

  /** Draws the geofence box as a wireframe (null: none); the container's data-geofence names it. */
  private setGeofence(g: Geofence | null): void {
    this.geofence = g;
    this.fence.visible = g !== null;
    this.fence.geometry.setAttribute('position', new THREE.BufferAttribute(g ? boxEdges(g) : new Float32Array(0), 3));
    this.fence.geometry.computeBoundingSphere();
    if (g) this.container.dataset.geofence = `${g.min.join(',')};${g.max.join(',')}`;
    else delete this.container.dataset.geofence;
  }

  /** Pixels per CSS pixel: at most 1 on software WebGL (2 on a GPU), less for a crowd there. */
  private pixelRatio(crowd: boolean): number {
    const dpr = Math.min(window.devicePixelRatio || 1, this.soft ? 1 : 2);
    return this.soft && crowd ? dpr * SOFT_CROWD_PIXEL_RATIO : dpr;
  }

  /** Draw rate and resolution for a crowd (more than LOD_ABOVE agents) or a few agents. */
  private setCrowd(crowd: boolean): void {
    this.minInterval = this.soft && crowd ? SOFT_CROWD_INTERVAL_MS : RENDER_INTERVAL_MS;
    const r = this.pixelRatio(crowd);
    if (this.renderer && this.renderer.getPixelRatio() !== r) {
      this.renderer.setPixelRatio(r);
      this.resize();
    }
  }

  /** Clears agents and trails (seek in a replay, new mission). */
  reset(): void {
    for (const l of this.labelObjs.values()) {
      l.element.remove();
      this.scene.remove(l);
    }
    this.trails.clear();
    this.pairs.clear();
    this.avoidLinks = [];
    this.avoiding = [];
    this.marks.count = 0;
    (this.pairLines.geometry as THREE.BufferGeometry).setDrawRange(0, 0);
    (this.avoidLines.geometry as THREE.BufferGeometry).setDrawRange(0, 0);
    this.labelObjs.clear();
    this.index.clear();
    this.latest.clear();
    this.quads.count = 0;
    this.noses.count = 0;
    this.ghosts.count = 0;
    this.refMarker.visible = false;
    this.frames = 0;
    this.framed = false;
    this.dirty = true;
  }

  private rebuildTrails(agents: number): void {
    this.scene.remove(this.trails.lines);
    this.trails.dispose();
    this.trails = new TrailSet(trailLength(agents), agents);
    this.scene.add(this.trails.lines);
    for (const [id, i] of this.index) this.trails.add(id, i, this.colorOf(id, i));
  }

  private colorOf(id: number, i: number): THREE.Color {
    const isLeader = id === this.leader;
    return new THREE.Color(agentColor(isLeader ? 0 : i - 1, isLeader));
  }

  private slotOf(id: number): number {
    let i = this.index.get(id);
    if (i !== undefined) return i;
    i = this.index.size;
    // A crowd without a mission document (agents only): shorter trails from here on.
    if (i === CROWD + 1 && this.trails.perAgent === TRAIL_POINTS) this.rebuildTrails(4 * CROWD);
    if (i === LOD_ABOVE + 1) this.setCrowd(true);
    if (i >= MAX_AGENTS) return MAX_AGENTS - 1;
    this.index.set(id, i);
    const color = this.colorOf(id, i);
    this.quads.setColorAt(i, color);
    if (this.quads.instanceColor) this.quads.instanceColor.needsUpdate = true;
    this.quads.count = Math.max(this.quads.count, i + 1);
    this.noses.count = this.quads.count;
    this.tmp.position.set(0, 0, -1000); // hidden until the first sample
    this.tmp.updateMatrix();
    this.quads.setMatrixAt(i, this.tmp.matrix);
    this.noses.setMatrixAt(i, this.tmp.matrix);
    this.trails.add(id, i, color);
    const div = document.createElement('div');
    div.className = 'agent-label';
    div.textContent = String(id);
    const label = new CSS2DObject(div);
    label.visible = this.showLabels;
    this.scene.add(label);
    this.labelObjs.set(id, label);
    return i;
  }

  /** Applies one telemetry frame: poses, trails, ghosts. */
  update(f: Frame, withTrail = true): void {
    this.frames++;
    let flagged = false;
    for (const a of f.agents) {
      if (a.safety_active || a.geofence_limited) flagged = true;
      this.latest.set(a.id, a);
      const i = this.slotOf(a.id);
      const e = a.euler_rad ?? [0, 0, 0];
      this.tmp.position.set(a.p_m[0], a.p_m[1], a.p_m[2]);
      this.tmp.rotation.set(e[0], e[1], e[2], 'ZYX');
      this.tmp.scale.setScalar(QUAD_SCALE);
      this.tmp.updateMatrix();
      this.quads.setMatrixAt(i, this.tmp.matrix);
      this.noses.setMatrixAt(i, this.tmp.matrix);
      const label = this.labelObjs.get(a.id)!;
      label.position.set(a.p_m[0], a.p_m[1], a.p_m[2] + 0.45);
      label.element.classList.toggle('lost', a.status === 'lost');
      if (withTrail) this.trails.push(a.id, a.p_m);
    }
    this.quads.instanceMatrix.needsUpdate = true;
    this.noses.instanceMatrix.needsUpdate = true;
    this.updateGhosts();
    if (flagged || this.selected >= 0 || this.pairs.size || this.avoiding.length || this.avoidLinks.length) this.updateMarks();
    this.dirty = true;
  }

  private updateGhosts(): void {
    // A slot is where the follower should be: the leader's position plus the slot offset
    // turned by the leader's yaw (MATH.md §7, (7.2)). After a promotion the slots belong
    // to a new leader, and during formation changes the slots move: then the followers' own
    // references (p_ref_m) stand in.
    let leader: AgentTelemetry | undefined;
    for (const a of this.latest.values()) if (a.role === 'leader') leader = leader ?? a;
    leader = leader ?? this.latest.get(this.leader);
    let n = 0;
    const place = (p: Vec3) => {
      this.tmp.position.set(p[0], p[1], p[2]);
      this.tmp.rotation.set(0, 0, 0);
      this.tmp.scale.setScalar(1);
      this.tmp.updateMatrix();
      this.ghosts.setMatrixAt(n++, this.tmp.matrix);
    };
    const original = leader !== undefined && leader.id === this.leader;
    for (const a of this.latest.values()) {
      if (a === leader || a.role === 'leader') continue;
      const s = original && !this.movingSlots ? this.slots.get(a.id) : undefined;
      if (s && leader) place(slotWorld(leader.p_m, leader.euler_rad?.[2] ?? 0, s));
      else if (a.p_ref_m) place(a.p_ref_m);
    }
    this.ghosts.count = n;
    this.ghosts.instanceMatrix.needsUpdate = true;
    if (leader?.p_ref_m) {
      this.refMarker.position.set(leader.p_ref_m[0], leader.p_ref_m[1], leader.p_ref_m[2]);
      this.refMarker.visible = true;
    }
  }

  /** Rings on the selected agent and the agents of too-close pairs, lines between pairs. */
  private updateMarks(): void {
    let n = 0;
    const white = new THREE.Color(WHITE);
    const red = new THREE.Color(RED);
    const amber = new THREE.Color(AMBER);
    const ring = (id: number, c: THREE.Color, scale: number) => {
      const a = this.latest.get(id);
      if (!a || n >= 2 * MAX_AGENTS) return;
      this.tmp.position.set(a.p_m[0], a.p_m[1], a.p_m[2]);
      this.tmp.rotation.set(0, 0, 0);
      this.tmp.scale.setScalar(QUAD_SCALE * scale);
      this.tmp.updateMatrix();
      this.marks.setMatrixAt(n, this.tmp.matrix);
      this.marks.setColorAt(n++, c);
    };
    if (this.selected >= 0) ring(this.selected, white, 1);
    const ids = new Set<number>();
    for (const p of this.pairs.values()) ids.add(p.a).add(p.b);
    for (const id of ids) ring(id, red, 1.15);
    this.avoiding = [];
    for (const a of this.latest.values()) {
      if (!a.safety_active && !a.geofence_limited) continue;
      this.avoiding.push(a.id);
      ring(a.id, amber, 1.35);
    }
    this.marks.count = n;
    this.marks.instanceMatrix.needsUpdate = true;
    if (this.marks.instanceColor) this.marks.instanceColor.needsUpdate = true;
    this.fillLines(this.pairLines, [...this.pairs.values()].map((p) => [p.a, p.b]));
    this.fillLines(this.avoidLines, this.avoidLinks);
    this.avoidLines.computeLineDistances();
    this.dirty = true;
  }

  /** One segment per pair of agents (both with a sample) into a LineSegments' buffer. */
  private fillLines(lines: THREE.LineSegments, pairs: [number, number][]): void {
    const g = lines.geometry as THREE.BufferGeometry;
    let attr = g.getAttribute('position') as THREE.BufferAttribute;
    if (attr.count < pairs.length * 2) {
      attr = new THREE.BufferAttribute(new Float32Array(Math.max(16, pairs.length * 4) * 3), 3);
      g.setAttribute('position', attr);
    }
    let k = 0;
    for (const [ia, ib] of pairs) {
      const a = this.latest.get(ia);
      const b = this.latest.get(ib);
      if (!a || !b) continue;
      attr.setXYZ(k++, a.p_m[0], a.p_m[1], a.p_m[2]);
      attr.setXYZ(k++, b.p_m[0], b.p_m[1], b.p_m[2]);
    }
    attr.needsUpdate = true;
    g.setDrawRange(0, k);
  }

  private frameOn(pts: Vec3[]): void {
    const box = new THREE.Box3().setFromPoints(pts.map((p) => new THREE.Vector3(...p)));
    for (const s of this.slots.values()) box.expandByPoint(new THREE.Vector3(s.start[0], s.start[1], s.start[2]));
    const c = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3()).length();
    const d = Math.max(size * 1.1, 8);
    this.camera.position.set(c.x - 0.55 * d, c.y - 0.75 * d, c.z + 0.55 * d);
    this.controls?.target.copy(c);
    this.controls?.update();
    this.framed = true;
  }

  private centroid(): THREE.Vector3 | null {
    if (!this.latest.size) return null;
    const c = new THREE.Vector3();
    for (const a of this.latest.values()) c.add(new THREE.Vector3(a.p_m[0], a.p_m[1], a.p_m[2]));
    return c.divideScalar(this.latest.size);
  }

  private resize(): void {
    const w = Math.max(this.container.clientWidth, 10);
    const hgt = Math.max(this.container.clientHeight, 10);
    this.camera.aspect = w / hgt;
    this.camera.updateProjectionMatrix();
    this.renderer?.setSize(w, hgt, false);
    if (this.renderer) {
      this.renderer.domElement.style.width = `${w}px`;
      this.renderer.domElement.style.height = `${hgt}px`;
    }
    this.labels.setSize(w, hgt);
    this.dirty = true;
  }

  private loop(now: number): void {
    this.raf = requestAnimationFrame(this.loop);
    if (!this.dirty || now - this.lastRender < this.minInterval || !this.container.offsetParent) return;
    this.lastRender = now;
    this.dirty = false;
    if (this.follow && this.controls) {
      const c = this.centroid();
      if (c) {
        // Move camera and target together so the user's chosen angle is kept.
        const delta = c.sub(this.controls.target).multiplyScalar(this.framed ? 0.15 : 1);
        if (delta.lengthSq() > 1e-8) {
          this.controls.target.add(delta);
          this.camera.position.add(delta);
          // Easing on towards the centroid: another frame only while the step is visible
          // (1 cm); otherwise the next telemetry frame moves the camera on.
          if (delta.lengthSq() > 1e-4) this.dirty = true;
        }
      }
    }
    const t0 = performance.now();
    this.renderer?.render(this.scene, this.camera);
    if (this.showLabels) this.labels.render(this.scene, this.camera);
    this.renderMs += performance.now() - t0;
    this.renders++;
  }

  /** Cheap counters (window.__swarmStats): frames applied, frames drawn, time in render calls [ms]. */
  counters(): { frames: number; renders: number; renderMs: number; drawCalls: number } {
    return { frames: this.frames, renders: this.renders, renderMs: this.renderMs, drawCalls: this.renderer?.info.render.calls ?? 0 };
  }

  /** What is drawn, for tests and diagnostics (read back from the instance matrices). */
  debug(): SceneDebug {
    const agents: SceneDebug['agents'] = [];
    const m = new THREE.Matrix4();
    const p = new THREE.Vector3();
    const q = new THREE.Quaternion();
    const s = new THREE.Vector3();
    for (const [id, i] of this.index) {
      this.quads.getMatrixAt(i, m);
      m.decompose(p, q, s);
      const e = new THREE.Euler().setFromQuaternion(q, 'ZYX');
      agents.push({ id, p: [p.x, p.y, p.z], yaw: e.z });
    }
    const trailPoints: Record<number, number> = {};
    for (const id of this.index.keys()) trailPoints[id] = this.trails.points(id);
    const separation = [...this.pairs.values()].map((p): [number, number] => [p.a, p.b]);
    return {
      agents,
      frames: this.frames,
      trailPoints,
      ghosts: this.ghosts.count,
      pathPoints: this.pathPoints,
      renders: this.renders,
      drawCalls: this.renderer?.info.render.calls ?? 0,
      selected: this.selected,
      separation,
      rings: this.marks.count,
      pairVertices: this.pairLines.geometry.drawRange.count,
      avoiding: [...this.avoiding].sort((a, b) => a - b),
      avoidVertices: Math.min(this.avoidLines.geometry.drawRange.count, this.avoidLines.geometry.getAttribute('position').count),
      geofence: this.geofence ? { min: [...this.geofence.min], max: [...this.geofence.max] } : null,
      fenceVertices: this.fence.visible ? this.fence.geometry.getAttribute('position').count : 0,
    };
  }

  dispose(): void {
    cancelAnimationFrame(this.raf);
    this.ro.disconnect();
    this.controls?.dispose();
    this.trails.dispose();
    for (const g of [this.fullGeom, this.crowdGeom, this.fullNose, this.crowdNose]) g.dispose();
    this.renderer?.dispose();
  }
}

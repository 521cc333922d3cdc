// Every agent's trail in one THREE.LineSegments (one draw call for the whole swarm): each
// agent owns `perAgent` segment slots of a shared, preallocated buffer and writes them as a
// ring (the newest segment overwrites the oldest), so adding a point costs two vertex writes
// and no copying. Unused slots hold a degenerate segment far below the ground.

import * as THREE from 'three';
import type { Vec3 } from './mission';

const HIDDEN_Z = -1000;
/** Points closer than this to an agent's previous trail point are not added [m]. */
const MIN_STEP_M = 0.02;

interface Ring {
  slot: number; // the agent's index: segments [slot * perAgent, (slot + 1) * perAgent)
  next: number; // ring position of the next segment
  count: number; // segments written, at most perAgent
  last: Vec3 | null;
}

export class TrailSet {
  readonly lines: THREE.LineSegments;
  private pos: Float32Array;
  private col: Float32Array;
  private rings = new Map<number, Ring>();
  private capacity: number; // agents the buffers hold

  constructor(
    readonly perAgent: number,
    agents = 16,
  ) {
    this.capacity = Math.max(1, agents);
    this.pos = new Float32Array(0);
    this.col = new Float32Array(0);
    const mat = new THREE.LineBasicMaterial({ vertexColors: true, transparent: true, opacity: 0.75 });
    this.lines = new THREE.LineSegments(new THREE.BufferGeometry(), mat);
    this.lines.frustumCulled = false;
    this.allocate(this.capacity);
  }

  private allocate(agents: number): void {
    const n = agents * this.perAgent * 2; // vertices
    const pos = new Float32Array(n * 3);
    for (let i = 2; i < pos.length; i += 3) pos[i] = HIDDEN_Z;
    pos.set(this.pos.subarray(0, Math.min(this.pos.length, pos.length)));
    const col = new Float32Array(n * 3);
    col.set(this.col.subarray(0, Math.min(this.col.length, col.length)));
    this.pos = pos;
    this.col = col;
    this.capacity = agents;
    const g = this.lines.geometry;
    g.setAttribute('position', new THREE.BufferAttribute(pos, 3).setUsage(THREE.DynamicDrawUsage));
    g.setAttribute('color', new THREE.BufferAttribute(col, 3));
    g.setDrawRange(0, n);
  }

  /** Registers agent `id` (its slot and colour); grows the buffers when needed. */
  add(id: number, slot: number, color: THREE.Color): void {
    if (this.rings.has(id)) return;
    if (slot >= this.capacity) this.allocate(Math.max(slot + 1, this.capacity * 2));
    this.rings.set(id, { slot, next: 0, count: 0, last: null });
    const v0 = slot * this.perAgent * 2;
    for (let v = v0; v < v0 + this.perAgent * 2; ++v) this.col.set([color.r, color.g, color.b], v * 3);
    (this.lines.geometry.getAttribute('color') as THREE.BufferAttribute).needsUpdate = true;
  }

  /** Appends a point to agent `id`'s trail (ignored below MIN_STEP_M from the last one). */
  push(id: number, p: Vec3): void {
    const r = this.rings.get(id);
    if (!r) return;
    const l = r.last;
    if (l && Math.hypot(p[0] - l[0], p[1] - l[1], p[2] - l[2]) < MIN_STEP_M) return;
    if (l) {
      const v = (r.slot * this.perAgent + r.next) * 6;
      this.pos[v] = l[0];
      this.pos[v + 1] = l[1];
      this.pos[v + 2] = l[2];
      this.pos[v + 3] = p[0];
      this.pos[v + 4] = p[1];
      this.pos[v + 5] = p[2];
      r.next = (r.next + 1) % this.perAgent;
      r.count = Math.min(r.count + 1, this.perAgent);
      (this.lines.geometry.getAttribute('position') as THREE.BufferAttribute).needsUpdate = true;
    }
    r.last = [p[0], p[1], p[2]];
  }

  /** Points in agent `id`'s trail (segments + 1 once it has one). */
  points(id: number): number {
    const r = this.rings.get(id);
    return r ? r.count + (r.last ? 1 : 0) : 0;
  }

  /** Forgets every trail (keeps the buffers). */
  clear(): void {
    this.rings.clear();
    this.pos.fill(0);
    for (let i = 2; i < this.pos.length; i += 3) this.pos[i] = HIDDEN_Z;
    (this.lines.geometry.getAttribute('position') as THREE.BufferAttribute).needsUpdate = true;
  }

  dispose(): void {
    this.lines.geometry.dispose();
    (this.lines.material as THREE.Material).dispose();
  }
}

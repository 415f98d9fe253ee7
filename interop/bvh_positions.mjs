// Prints world positions of every BVH joint at chosen frames, as three.js's BVHLoader poses
// them, in the JSON shape of `bvh2gltf inspect --json --frames`.
//
//   node bvh_positions.mjs FILE.bvh 0,10,99
import { readFileSync } from 'node:fs';
import { Vector3 } from 'three';
import { BVHLoader } from 'three/addons/loaders/BVHLoader.js';

const [file, frameList] = process.argv.slice(2);
if (!file || !frameList) {
  console.error('usage: node bvh_positions.mjs FILE.bvh FRAME[,FRAME...]');
  process.exit(2);
}
const { skeleton, clip } = new BVHLoader().parse(readFileSync(file, 'utf8'));
const joints = skeleton.bones.filter((b) => b.name !== 'ENDSITE');
// BVHLoader makes a position track and a quaternion track per joint, in bone order. Tracks
// are matched by index: joint names with '.' or ':' do not survive three's track-name parsing.
if (clip.tracks.length !== 2 * joints.length) {
  throw new Error(`expected ${2 * joints.length} tracks, found ${clip.tracks.length}`);
}
const frameCount = clip.tracks[0].times.length;
const root = skeleton.bones[0];
const world = new Vector3();
const poses = frameList.split(',').map(Number).map((frame) => {
  joints.forEach((bone, i) => {
    const p = clip.tracks[2 * i].values;
    const q = clip.tracks[2 * i + 1].values;
    bone.position.set(p[3 * frame], p[3 * frame + 1], p[3 * frame + 2]);
    bone.quaternion.set(q[4 * frame], q[4 * frame + 1], q[4 * frame + 2], q[4 * frame + 3]);
  });
  root.updateMatrixWorld(true);
  const positions = {};
  for (const bone of joints) positions[bone.name] = bone.getWorldPosition(world).toArray();
  return { frame, positions };
});
process.stdout.write(JSON.stringify({ frame_count: frameCount, poses }));

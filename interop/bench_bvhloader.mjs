// Times three.js's BVHLoader.parse on one file: the baseline of `cargo bench --bench bvh_parse`.
//
//   node bench_bvhloader.mjs FILE.bvh RUNS
// Prints {"runs": N, "min_ms": ..., "median_ms": ...}. The file is read once, before timing.
import { readFileSync } from 'node:fs';
import { performance } from 'node:perf_hooks';
import { BVHLoader } from 'three/addons/loaders/BVHLoader.js';

const [file, runsArg] = process.argv.slice(2);
const runs = Number(runsArg ?? 5);
const text = readFileSync(file, 'utf8');
const loader = new BVHLoader();
loader.parse(text); // warm up the JIT
const times = [];
for (let i = 0; i < runs; i++) {
  const start = performance.now();
  const { clip } = loader.parse(text);
  times.push(performance.now() - start);
  if (clip.tracks.length === 0) throw new Error('no tracks');
}
times.sort((a, b) => a - b);
process.stdout.write(JSON.stringify({ runs, min_ms: times[0], median_ms: times[Math.floor(runs / 2)] }));

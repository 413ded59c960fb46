// Loads .glb files with three.js's GLTFLoader (the loader of the most common web viewer), in Node, and checks what a
// player needs: a mesh or points with morph targets named in morphTargetDictionary, and for files with an animation,
// a clip whose weights track drives the morph influences.
// Usage: node load_gltf_three.mjs THREE_PACKAGE_DIR FILE.glb...   Exit 0 when every file passes, 1 on a failure,
// 2 when three.js is missing.
import fs from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';

const [threeDir, ...files] = process.argv.slice(2);
if (!threeDir || files.length === 0 || !fs.existsSync(path.join(threeDir, 'package.json'))) {
  console.error(`load_gltf_three: three.js is not installed at ${threeDir}; run scripts/setup.sh`);
  process.exit(2);
}
const three = await import(pathToFileURL(path.join(threeDir, 'build', 'three.module.js')).href);
const { GLTFLoader } = await import(pathToFileURL(path.join(threeDir, 'examples', 'jsm', 'loaders', 'GLTFLoader.js')).href);

function load(file) {
  const buf = fs.readFileSync(file);
  const ab = buf.buffer.slice(buf.byteOffset, buf.byteOffset + buf.byteLength);
  return new Promise((resolve, reject) => new GLTFLoader().parse(ab, '', resolve, reject));
}

let failed = false;
for (const file of files) {
  try {
    const gltf = await load(file);
    let node = null;
    gltf.scene.traverse((o) => { if ((o.isMesh || o.isPoints) && !node) node = o; });
    if (!node) throw new Error('no mesh or points');
    const morphs = (node.geometry.morphAttributes.position || []).length;
    const names = Object.keys(node.morphTargetDictionary || {});
    if (morphs === 0 || names.length !== morphs) throw new Error(`${morphs} morph targets, ${names.length} names`);
    let peak = 0;
    if (gltf.animations.length > 0) {
      const clip = gltf.animations[0];
      if (!clip.tracks.some((t) => t.name.endsWith('.morphTargetInfluences'))) throw new Error('no weights track');
      const mixer = new three.AnimationMixer(gltf.scene);
      mixer.clipAction(clip).play();
      for (let i = 1; i <= 20; ++i) {
        mixer.setTime((clip.duration * i) / 21);
        peak = Math.max(peak, ...node.morphTargetInfluences);
      }
      if (!(peak > 0)) throw new Error('the animation never sets a morph weight');
    }
    console.log(`${file}: ${node.geometry.attributes.position.count} vertices, ${morphs} morph targets ` +
                `(${names.slice(0, 3).join(', ')}...), ${gltf.animations.length} animation(s), peak weight ${peak.toFixed(3)}`);
  } catch (e) {
    console.error(`${file}: three.js GLTFLoader failed: ${e.message || e}`);
    failed = true;
  }
}
process.exit(failed ? 1 : 0);

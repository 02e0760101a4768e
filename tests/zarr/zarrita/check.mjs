// tests/zarr's Zarr v3 stores read by zarrita (npm, an implementation independent of IVIE's):
// every level, time point and channel must equal the raw bytes write_stores.py wrote beside
// them, which test_zarr compares IVIE's reader with. So the v3 writer is checked against the spec
// as another reader understands it. Usage: node check.mjs OUT_DIR NAME...; exit 77 without zarrita.
// Depends on: Node.js, zarrita and @zarrita/storage (npm ci here; deploy/install-deps.sh).
import fs from "node:fs";

let zarr, FileSystemStore;
try {
  zarr = await import("zarrita");
  FileSystemStore = (await import("@zarrita/storage/fs")).default;
} catch (e) {
  console.error(`check.mjs: zarrita is missing (npm ci in tests/zarr/zarrita): ${e.message}`);
  process.exit(77);
}

const [dir, ...names] = process.argv.slice(2);
let failures = 0;
for (const name of names) {
  const root = `${dir}/${name}.zarr`;
  const group = JSON.parse(fs.readFileSync(`${root}/zarr.json`, "utf8"));
  const ms = group.attributes.ome.multiscales[0];
  const axes = ms.axes.map((a) => a.name);
  const store = new FileSystemStore(root);
  for (const [level, ds] of ms.datasets.entries()) {
    const arr = await zarr.open.v3(zarr.root(store).resolve(ds.path), { kind: "array" });
    const times = axes.includes("t") ? arr.shape[axes.indexOf("t")] : 1;
    const channels = axes.includes("c") ? arr.shape[axes.indexOf("c")] : 1;
    for (let t = 0; t < times; ++t) {
      for (let c = 0; c < channels; ++c) {
        const selection = axes.map((a) => (a === "t" ? t : a === "c" ? c : null));
        const got = await zarr.get(arr, selection);
        // zarrita hands back a strided view (a transposed chunk keeps its stored order): copied
        // into C order, as the raw file is.
        const out = new got.data.constructor(got.data.length);
        const index = got.shape.map(() => 0);
        for (let n = 0; n < out.length; ++n) {
          out[n] = got.data[index.reduce((at, i, d) => at + i * got.stride[d], 0)];
          for (let d = index.length - 1; d >= 0 && ++index[d] === got.shape[d]; --d) index[d] = 0;
        }
        const bytes = Buffer.from(out.buffer, out.byteOffset, out.byteLength);
        const want = fs.readFileSync(`${dir}/${name}.expected/${level}_${t}_${c}.raw`);
        if (!bytes.equals(want)) {
          console.error(`${name} level ${level} t ${t} c ${c}: zarrita reads other samples`);
          ++failures;
        }
      }
    }
  }
  console.log(`${name}: zarrita agrees`);
}
process.exit(failures ? 1 : 0);

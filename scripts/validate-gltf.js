// The Khronos glTF-Validator over files: `node scripts/validate-gltf.js FILE...`
// prints each file's error and warning counts and their messages; exits 1
// when any file has an error. The `gltf-validator` npm package must be
// resolvable (NODE_PATH, or `npm install gltf-validator` beside it).
const v = require('gltf-validator');
const fs = require('fs');
const path = require('path');
(async () => {
  let bad = 0;
  for (const f of process.argv.slice(2)) {
    const data = new Uint8Array(fs.readFileSync(f));
    const report = await v.validateBytes(data, {
      uri: f,
      externalResourceFunction: (uri) => new Promise((res, rej) => {
        fs.readFile(path.resolve(path.dirname(f), decodeURIComponent(uri)), (e, d) => e ? rej(e.toString()) : res(new Uint8Array(d)));
      }),
    });
    const i = report.issues;
    console.log(`${f}: ${i.numErrors} errors, ${i.numWarnings} warnings`);
    for (const m of i.messages) if (m.severity <= 1) console.log(`  ${m.severity == 0 ? 'error' : 'warning'} ${m.code} ${m.pointer || ''}: ${m.message}`);
    if (i.numErrors > 0) bad++;
  }
  process.exit(bad ? 1 : 0);
})();

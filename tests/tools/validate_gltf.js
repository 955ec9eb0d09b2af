// Validates glTF/glb files with the Khronos glTF validator (npm gltf-validator).
// Usage: node validate_gltf.js FILE...   Exit 0 when no file has errors; prints the issue counts.
const path = require("path");
const fs = require("fs");
const validator = require(path.join(__dirname, "node_modules", "gltf-validator"));
(async () => {
  let bad = 0;
  for (const f of process.argv.slice(2)) {
    const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(f)));
    const i = report.issues;
    console.log(`${f}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos`);
    for (const m of i.messages.filter((m) => m.severity <= 1)) console.log(`  ${m.code} ${m.pointer || ""}: ${m.message}`);
    if (i.numErrors > 0) bad++;
  }
  process.exit(bad ? 1 : 0);
})().catch((e) => {
  console.error(e);
  process.exit(2);
});

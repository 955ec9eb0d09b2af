// Validates glTF/glb files with the Khronos glTF validator (npm gltf-validator).
// Usage: node validate_gltf.js [--no-warnings] FILE...   Exit 0 when no file has errors (nor,
// with --no-warnings, warnings); prints the issue counts of each file.
const path = require("path");
const fs = require("fs");
const validator = require(path.join(__dirname, "node_modules", "gltf-validator"));
(async () => {
  let bad = 0;
  const args = process.argv.slice(2);
  const strict = args[0] === "--no-warnings";
  for (const f of strict ? args.slice(1) : args) {
    const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(f)));
    const i = report.issues;
    console.log(`${f}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos`);
    for (const m of i.messages.filter((m) => m.severity <= 1)) console.log(`  ${m.code} ${m.pointer || ""}: ${m.message}`);
    if (i.numErrors > 0 || (strict && i.numWarnings > 0)) bad++;
  }
  process.exit(bad ? 1 : 0);
})().catch((e) => {
  console.error(e);
  process.exit(2);
});

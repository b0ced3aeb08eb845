// Runs the Khronos glTF-Validator on each file named on the command line and prints one JSON line per file:
// {"file", "errors", "warnings", "infos", "messages": [{code, severity, pointer, message}]} (severity 0 error,
// 1 warning). Needs the npm package `gltf-validator` where node finds it (NODE_PATH or a node_modules above).
const fs = require('fs');
const path = require('path');
const validator = require('gltf-validator');

async function main() {
  for (const file of process.argv.slice(2)) {
    const data = new Uint8Array(fs.readFileSync(file));
    const dir = path.dirname(file);
    const report = await validator.validateBytes(data, {
      uri: path.basename(file),
      maxIssues: 100,
      externalResourceFunction: (uri) =>
        new Promise((resolve, reject) => {
          fs.readFile(path.join(dir, decodeURIComponent(uri)), (err, d) => (err ? reject(err.toString()) : resolve(new Uint8Array(d))));
        }),
    });
    const i = report.issues;
    console.log(JSON.stringify({
      file,
      errors: i.numErrors,
      warnings: i.numWarnings,
      infos: i.numInfos,
      messages: i.messages.filter((m) => m.severity <= 1).map((m) => ({ code: m.code, severity: m.severity, pointer: m.pointer, message: m.message })),
    }));
  }
}
main().catch((e) => { console.error(String(e)); process.exit(1); });

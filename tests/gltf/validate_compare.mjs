// Runs the Khronos glTF-Validator on INPUT.glb and on OUTPUT.glb (the same file rewritten with morph
// targets added) and exits 1 when OUTPUT has an error or a warning that INPUT does not have (the same
// code at the same JSON pointer), printing both files' counts and every new issue.
import { readFileSync } from 'node:fs';
import { basename } from 'node:path';
import validator from 'gltf-validator';

const [input, output] = process.argv.slice(2);
async function issues(file) {
  const report = await validator.validateBytes(new Uint8Array(readFileSync(file)), {
    uri: basename(file), format: 'glb', maxIssues: 0, writeTimestamp: false,
  });
  const i = report.issues;
  console.log(`${basename(file)}: glTF-Validator ${report.validatorVersion}: ${i.numErrors} errors, ` +
              `${i.numWarnings} warnings, ${i.numInfos} infos, ${i.numHints} hints`);
  return i.messages;
}
const key = (m) => `${m.code} ${m.pointer ?? ''}`;
const before = new Set((await issues(input)).map(key));
const fresh = (await issues(output)).filter((m) => m.severity <= 1 && !before.has(key(m)));
for (const m of fresh)
  console.log(`  new ${m.severity === 0 ? 'error' : 'warning'} ${m.code} at ${m.pointer ?? ''}: ${m.message}`);
console.log(`${basename(output)}: ${fresh.length} errors or warnings that ${basename(input)} does not have`);
process.exit(fresh.length ? 1 : 0);

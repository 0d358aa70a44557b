// actionlint on workflow files, through the npm package `actionlint` (a wasm build that
// node runs): the PyPI wrapper downloads a binary from GitHub while it builds, which these
// machines cannot reach. Usage: node tools/actionlint.cjs MODULE_DIR FILE...
// Prints each finding as file:line:col: message [kind]; exits 1 when there is any.
const { readFileSync } = require("node:fs");
const path = require("node:path");

async function main() {
  const [moduleDir, ...files] = process.argv.slice(2);
  const { createLinter } = require(path.resolve(moduleDir, "node_modules", "actionlint"));
  const lint = await createLinter();
  let findings = 0;
  for (const file of files) {
    for (const r of lint(readFileSync(file, "utf8"), file)) {
      console.log(`${r.file}:${r.line}:${r.column}: ${r.message} [${r.kind}]`);
      findings += 1;
    }
  }
  console.log(`actionlint: ${files.length} file(s), ${findings} finding(s)`);
  process.exit(findings ? 1 : 0);
}

main().catch((e) => {
  console.error(`actionlint: ${e}`);
  process.exit(2);
});

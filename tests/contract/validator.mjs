// JSON Schema 2020-12 validation of the API contract with ajv, for the tests.
//
//   node validator.mjs SCHEMA_DIR --serve
//     Reads one JSON request per line on stdin, {"schema": {...}, "value": ...},
//     and answers one JSON line per request: {"errors": ["#/a/b: must be ..."]}
//     (empty when valid). The schema may $ref its siblings in SCHEMA_DIR by
//     file name. The C++ tests' ValidateAgainstSchema talks to this process.
//   node validator.mjs SCHEMA_DIR --check
//     Compiles every *.json in SCHEMA_DIR in ajv's strict mode (an unknown
//     keyword, a bad $ref or a misspelt type fails); prints one line per file,
//     exits 1 when any fails.
import fs from 'node:fs';
import path from 'node:path';
import readline from 'node:readline';
import Ajv2020 from 'ajv/dist/2020.js';

const [dir, mode] = process.argv.slice(2);
if (!dir || (mode !== '--serve' && mode !== '--check')) {
  console.error('usage: node validator.mjs SCHEMA_DIR --serve|--check');
  process.exit(2);
}

// Every sibling, keyed by its $id (the file name), in one strict ajv.
function newAjv() {
  const ajv = new Ajv2020({strict: true, allErrors: true, allowUnionTypes: true});
  const files = fs.readdirSync(dir).filter((f) => f.endsWith('.json')).sort();
  const loaded = [];
  for (const f of files) {
    const schema = JSON.parse(fs.readFileSync(path.join(dir, f), 'utf8'));
    if (schema.$id !== f) throw new Error(`${f}: $id must be its file name, got ${schema.$id}`);
    ajv.addSchema(schema);
    loaded.push(f);
  }
  return {ajv, loaded};
}

function describe(errors) {
  return (errors || []).map((e) => {
    const where = '#' + e.instancePath;
    const extra = e.params && e.params.additionalProperty !== undefined
      ? ` "${e.params.additionalProperty}"` : '';
    return `${where}: ${e.message}${extra} (${e.schemaPath})`;
  });
}

if (mode === '--check') {
  let failed = 0;
  let names;
  try {
    const {ajv, loaded} = newAjv();
    names = loaded;
    for (const f of names) {
      try {
        ajv.getSchema(f);  // compiles it and every $ref it reaches
        console.log(`ok ${f}`);
      } catch (e) {
        failed++;
        console.log(`FAIL ${f}: ${e.message}`);
      }
    }
  } catch (e) {
    console.log(`FAIL ${e.message}`);
    process.exit(1);
  }
  console.log(`${names.length - failed} of ${names.length} schema files compile`);
  process.exit(failed ? 1 : 0);
}

const {ajv} = newAjv();
const compiled = new Map();  // the schema's text → its validate function
const rl = readline.createInterface({input: process.stdin, crlfDelay: Infinity});
rl.on('line', (line) => {
  let answer;
  try {
    const {schema, value} = JSON.parse(line);
    const key = JSON.stringify(schema);
    let validate = compiled.get(key);
    if (!validate) {
      const own = {...schema};
      // A schema file as the test loaded it: the one already added, by $id.
      const known = own.$id && ajv.getSchema(own.$id);
      if (known && JSON.stringify(known.schema) === key) {
        validate = known;
      } else {
        delete own.$id;
        validate = ajv.compile(own);
      }
      compiled.set(key, validate);
    }
    answer = {errors: validate(value) ? [] : describe(validate.errors)};
  } catch (e) {
    answer = {errors: [`the validator could not check this: ${e.message}`]};
  }
  process.stdout.write(JSON.stringify(answer) + '\n');
});

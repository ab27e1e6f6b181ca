// Validates the server's real answers against proto/schemas (JSON Schema 2020-12).
import fs from 'node:fs';
import path from 'node:path';
import assert from 'node:assert/strict';
import Ajv2020 from 'ajv/dist/2020.js';
import addFormats from 'ajv-formats';
import { SOURCE_DIR } from './server.mjs';

const dir = path.join(SOURCE_DIR, 'proto/schemas');
const ajv = new Ajv2020({ allErrors: true, strict: false });
addFormats(ajv);
export const schemaNames = fs.readdirSync(dir).filter((f) => f.endsWith('.json')).map((f) => f.replace(/\.json$/, ''));
for (const f of schemaNames) ajv.addSchema(JSON.parse(fs.readFileSync(path.join(dir, `${f}.json`), 'utf8')));
const base = 'https://telerobot.invalid/schemas/';

export function expectSchema(name, value) {
  const validate = ajv.getSchema(`${base}${name}.json`);
  assert.ok(validate, `no schema ${name}`);
  const ok = validate(value);
  assert.ok(ok, `${name}: ${ajv.errorsText(validate.errors)} in ${JSON.stringify(value).slice(0, 400)}`);
}

export const openapi = JSON.parse(fs.readFileSync(path.join(SOURCE_DIR, 'proto/openapi.json'), 'utf8'));

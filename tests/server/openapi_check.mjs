// Checking HTTP exchanges against an OpenAPI 3.1 document (docs/openapi.json), for
// test_openapi.mjs: the route table against the documented operations, and each response
// (status, media type, required headers, body; SSE events one by one) against the schema the
// document gives it, with ajv (JSON Schema 2020-12) from web/node_modules.
import path from 'node:path';
import { createRequire } from 'node:module';

const METHODS = ['get', 'put', 'post', 'delete', 'options', 'head', 'patch', 'trace'];

/** JSON pointer (RFC 6901) of a list of keys. */
export function pointer(keys) {
  return '#/' + keys.map((k) => String(k).replace(/~/g, '~0').replace(/\//g, '~1')).join('/');
}

/** Every operation of `doc` as "METHOD /path". */
export function documentedOperations(doc) {
  const ops = [];
  for (const [p, item] of Object.entries(doc.paths ?? {})) {
    for (const m of METHODS) if (item[m]) ops.push(`${m.toUpperCase()} ${p}`);
  }
  return ops;
}

/** Differences between two lists of "METHOD /path": what each lacks of the other. */
export function compareOperations(routes, documented) {
  return {
    undocumented: routes.filter((r) => !documented.includes(r)),
    notRouted: documented.filter((d) => !routes.includes(d)),
  };
}

/** The Server-Sent-Events of a stream's text: [{event, id, data}] (comments skipped). */
export function parseSse(text) {
  const events = [];
  for (const block of text.split(/\n\n/)) {
    let event = 'message';
    let id = null;
    const data = [];
    let any = false;
    for (const line of block.split('\n')) {
      if (line === '' || line.startsWith(':')) continue;
      const i = line.indexOf(':');
      const field = i < 0 ? line : line.slice(0, i);
      const value = i < 0 ? '' : line.slice(i + 1).replace(/^ /, '');
      if (field === 'event') event = value;
      else if (field === 'id') id = value;
      else if (field === 'data') data.push(value);
      else if (field === 'retry') continue;
      else throw new Error(`SSE: unknown field "${field}" in ${JSON.stringify(block)}`);
      any = true;
    }
    if (any && data.length > 0) events.push({ event, id, data: data.join('\n') });
  }
  return events;
}

export class OpenApiChecker {
  /**
   * `doc`: a self-contained OpenAPI 3.1 document (internal $refs only); `webSrc`: web/, whose
   * node_modules hold ajv and ajv-formats.
   */
  constructor(doc, webSrc) {
    const require = createRequire(path.join(webSrc, 'package.json'));
    const Ajv2020 = require('ajv/dist/2020').default;
    const addFormats = require('ajv-formats').default ?? require('ajv-formats');
    this.doc = doc;
    this.ajv = new Ajv2020({ strict: false, allErrors: true, validateSchema: false });
    addFormats(this.ajv);
    this.base = 'urn:quadswarm:openapi-under-test';
    this.ajv.addSchema(doc, this.base);
    this.templates = Object.keys(doc.paths).map((t) => ({
      t,
      re: new RegExp('^' + t.replace(/[.]/g, '\\.').replace(/\{[^}]+\}/g, '[^/]+') + '$'),
    }));
    this.seen = new Map(); // "METHOD /template" -> Set of status codes
  }

  /** Follows a $ref to components (responses, parameters, ...); returns [object, keys]. */
  deref(obj, keys) {
    let o = obj;
    let k = keys;
    for (let i = 0; o && o.$ref && i < 10; ++i) {
      if (!o.$ref.startsWith('#/')) throw new Error(`only internal $refs are expected, found ${o.$ref}`);
      k = o.$ref.slice(2).split('/').map((s) => s.replace(/~1/g, '/').replace(/~0/g, '~'));
      o = k.reduce((a, s) => (a == null ? a : a[s]), this.doc);
      if (o === undefined) throw new Error(`$ref ${obj.$ref} resolves to nothing`);
    }
    return [o, k];
  }

  /** Validates `value` against the schema at JSON pointer `ptr` of the document; returns errors. */
  validateAt(ptr, value) {
    const v = this.ajv.getSchema(this.base + ptr);
    if (!v) throw new Error(`no schema at ${ptr}`);
    return v(value) ? [] : v.errors.map((e) => `${e.instancePath || '/'} ${e.message} (${e.schemaPath})`);
  }

  /** The documented template of a request path, or null. */
  templateOf(urlPath) {
    const m = this.templates.filter(({ re }) => re.test(urlPath));
    // A literal path wins over a template (like a router would): fewest parameters first.
    m.sort((a, b) => (a.t.match(/\{/g) || []).length - (b.t.match(/\{/g) || []).length);
    return m.length ? m[0].t : null;
  }

  /**
   * Checks one exchange: `method`, `urlPath` (no query), `status`, `headers` (a fetch Headers),
   * `body` (text). Returns a list of problems (empty: the response is as documented).
   */
  check(method, urlPath, status, headers, body) {
    const where = `${method} ${urlPath} -> ${status}`;
    const tpl = this.templateOf(urlPath);
    if (!tpl) return [`${where}: the path is not documented`];
    const op = this.doc.paths[tpl][method.toLowerCase()];
    if (!op) return [`${where}: ${method} is not documented on ${tpl}`];
    const key = `${method} ${tpl}`;
    if (!this.seen.has(key)) this.seen.set(key, new Set());
    this.seen.get(key).add(status);
    const documented = op.responses[String(status)] ?? op.responses[`${String(status)[0]}XX`];
    if (!documented) return [`${where}: status ${status} is not documented for ${key} (documented: ${Object.keys(op.responses).join(', ')})`];
    const [resp, keys] = this.deref(documented, ['paths', tpl, method.toLowerCase(), 'responses', String(status)]);
    const problems = [];
    for (const [h, spec] of Object.entries(resp.headers ?? {})) {
      if (spec.required && !headers.has(h)) problems.push(`${where}: the documented header ${h} is missing`);
    }
    const ct = (headers.get('content-type') ?? '').split(';')[0].trim().toLowerCase();
    const content = resp.content ?? {};
    if (Object.keys(content).length === 0) {
      if (body.length > 0) problems.push(`${where}: a body (${ct}) where the document gives none`);
      return problems;
    }
    if (!content[ct]) {
      problems.push(`${where}: media type "${ct}" is not documented (documented: ${Object.keys(content).join(', ')})`);
      return problems;
    }
    const schemaPtr = pointer([...keys, 'content', ct, 'schema']);
    if (ct === 'text/event-stream') {
      const events = parseSse(body);
      const named = content[ct]['x-swarm-events'] ?? {};
      for (const e of events) {
        if (!named[e.event]) {
          problems.push(`${where}: SSE event "${e.event}" is not documented (documented: ${Object.keys(named).join(', ')})`);
          continue;
        }
        let data;
        try {
          data = JSON.parse(e.data);
        } catch (err) {
          problems.push(`${where}: SSE event "${e.event}": data is not JSON: ${err.message}`);
          continue;
        }
        const errs = this.validateAt(pointer([...keys, 'content', ct, 'x-swarm-events', e.event]), data);
        for (const x of errs) problems.push(`${where}: SSE event "${e.event}" id ${e.id}: ${x}`);
      }
      for (const x of this.validateAt(schemaPtr, body)) problems.push(`${where}: the stream's text: ${x}`);
      return problems;
    }
    let value = body;
    if (ct === 'application/json' || ct.endsWith('+json')) {
      try {
        value = JSON.parse(body);
      } catch (err) {
        return [...problems, `${where}: the body is not JSON: ${err.message}`];
      }
    }
    for (const x of this.validateAt(schemaPtr, value)) problems.push(`${where}: body ${x}`);
    return problems;
  }

  /** Operations with no exchange of `cls` ("2" success, "4" client error) checked so far. */
  uncovered(cls) {
    return documentedOperations(this.doc).filter((op) => ![...(this.seen.get(op) ?? [])].some((s) => String(s)[0] === cls));
  }
}

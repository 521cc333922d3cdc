/// <reference types="vitest/config" />
// Vite build of the UI into web/dist (served by swarm_server at /). Relative base so the
// bundle works under any prefix; the paper missions are imported from ../missions at build
// time (server.fs.allow lets the dev server read them too). The API reference page
// (reference/, served at /reference/) is copied into dist/reference/ with Swagger UI's files
// from npm swagger-ui-dist.
import { defineConfig, type Plugin } from 'vite';
import { fileURLToPath } from 'node:url';
import fs from 'node:fs';
import path from 'node:path';

const repoRoot = fileURLToPath(new URL('..', import.meta.url));
const webRoot = fileURLToPath(new URL('.', import.meta.url));

/** Emits reference/index.html and init.js, and Swagger UI's bundle, CSS and licence. */
function apiReference(): Plugin {
  const ownFiles = ['index.html', 'init.js'];
  const swaggerFiles = ['swagger-ui-bundle.js', 'swagger-ui.css', 'LICENSE', 'NOTICE'];
  const swaggerDir = path.join(webRoot, 'node_modules', 'swagger-ui-dist');
  return {
    name: 'swarm-api-reference',
    apply: 'build',
    generateBundle() {
      const files = [
        ...ownFiles.map((f) => [f, path.join(webRoot, 'reference', f)]),
        ...swaggerFiles.map((f) => [f, path.join(swaggerDir, f)]),
      ];
      for (const [name, file] of files) {
        if (!fs.existsSync(file)) this.error(`API reference: ${file} not found (npm ci in web/ installs swagger-ui-dist)`);
        this.emitFile({ type: 'asset', fileName: `reference/${name}`, source: fs.readFileSync(file) });
      }
    },
  };
}

export default defineConfig({
  base: './',
  plugins: [apiReference()],
  server: {
    fs: { allow: [repoRoot] },
    // `npm run dev` against a running server: SWARM_API=http://127.0.0.1:8080 npm run dev
    proxy: process.env.SWARM_API ? { '/api': { target: process.env.SWARM_API, changeOrigin: true } } : undefined,
  },
  build: {
    outDir: 'dist',
    emptyOutDir: true,
    sourcemap: false,
    chunkSizeWarningLimit: 1200,
  },
  test: {
    include: ['tests/unit/**/*.test.ts'],
    environment: 'node',
  },
});

/// <reference types="vitest/config" />
// Vite build of the UI into web/dist (served by swarm_server at /). Relative base so the
// bundle works under any prefix; the paper missions are imported from ../missions at build
// time (server.fs.allow lets the dev server read them too).
import { defineConfig } from 'vite';
import { fileURLToPath } from 'node:url';

const repoRoot = fileURLToPath(new URL('..', import.meta.url));

export default defineConfig({
  base: './',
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

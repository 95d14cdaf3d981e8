import { defineConfig } from "vitest/config";

// During `npm run dev` the API (FastAPI on :8000 by default) is proxied so the
// dashboard runs same-origin exactly as it does when the backend serves dist/.
const backend = process.env.REHAB_BACKEND ?? "http://127.0.0.1:8000";

export default defineConfig({
  base: "/",
  build: {
    outDir: "dist",
    emptyOutDir: true,
    target: "es2022",
    sourcemap: false,
    chunkSizeWarningLimit: 600,
  },
  server: {
    proxy: {
      "/api": { target: backend, changeOrigin: false, ws: true },
      "/viewer": { target: backend, changeOrigin: false, ws: true },
    },
  },
  test: {
    environment: "node",
    include: ["tests/**/*.test.ts"],
  },
});

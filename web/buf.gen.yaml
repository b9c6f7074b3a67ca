# TypeScript messages and service descriptors from ../proto (protoc-gen-es, pinned in package.json).
version: v2
plugins:
  - local: node_modules/.bin/protoc-gen-es
    out: src/gen
    opt: target=ts

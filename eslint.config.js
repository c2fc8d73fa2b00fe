// ESLint (flat config) for the browser library, its tests and the JS benchmarks.
import js from '@eslint/js';
import globals from 'globals';

export default [
  { ignores: ['node_modules/', 'web/dist/', 'build/', '.venv/', 'data/'] },
  js.configs.recommended,
  {
    files: ['**/*.js', '**/*.mjs'],
    languageOptions: {
      ecmaVersion: 2023,
      sourceType: 'module',
      globals: { ...globals.browser, ...globals.worker, ...globals.node },
    },
    rules: {
      'no-unused-vars': ['error', { argsIgnorePattern: '^_', varsIgnorePattern: '^_', caughtErrors: 'none' }],
    },
  },
];

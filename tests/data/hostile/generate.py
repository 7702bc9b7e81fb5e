# Run from the repository root: python3 tests/data/hostile/generate.py
# Generates tests/data/hostile/*.toml: each a campaign file that must be refused
# with exit 2 naming FILE:LINE. Line numbers below count from the first line of
# `body`; the file gets one comment line on top, so the expectation is +1.
import os
BASE = ['name = "h"', '[grid]', 'maps = [5]', 'lr = [0.001]', 'seed = [1]', 'arch = ["bel"]']
def base(**repl):
    lines = list(BASE)
    for k, v in repl.items():
        idx = {'name': 0, 'maps': 2, 'lr': 3, 'seed': 4, 'arch': 5}[k]
        lines[idx] = v
    return lines
cases = []
def add(slug, lines, line, why):
    cases.append((slug, lines, line, why))
g = lambda extra: BASE + extra
# --- syntax
add('syntax-unclosed-string', base(name='name = "h'), 1, 'string not closed')
add('syntax-missing-equals', base(name='name "h"'), 1, 'no = after key')
add('syntax-duplicate-key', ['name = "h"', 'name = "i"'] + BASE[1:], 2, 'key given twice')
add('syntax-duplicate-table', BASE + ['[grid]'], 7, 'table defined twice')
add('syntax-unclosed-array', base(maps='maps = [5'), 4, 'array not closed (seen on the next line)')
add('syntax-unclosed-header', ['name = "h"', '[grid', 'maps = [5]'], 2, 'table header not closed')
add('syntax-bare-value', base(name='name = h'), 1, 'bare word as value')
add('syntax-bad-escape', base(name='name = "a\\q"'), 1, 'unknown escape')
add('syntax-leading-dot-float', base(lr='lr = [.5]'), 4, 'float without leading digit')
add('syntax-integer-overflow', base(seed='seed = [99999999999999999999]'), 5, 'integer beyond 64 bits')
add('syntax-trailing-garbage', base(maps='maps = [5] x'), 3, 'text after a value')
add('syntax-inline-table-trailing-comma', g(['[planner]', 'x = {a = 1,}']), 8, 'inline table with trailing comma')
# --- types
add('type-name-integer', base(name='name = 5'), 1, 'name must be a string')
add('type-name-bool', base(name='name = true'), 1, 'name must be a string')
add('type-name-date', base(name='name = 1979-05-27'), 1, 'name must be a string')
add('type-maps-string', base(maps='maps = "five"'), 3, 'axis must be an array')
add('type-maps-scalar', base(maps='maps = 5'), 3, 'axis must be an array')
add('type-lr-strings', base(lr='lr = ["0.001"]'), 4, 'lr must be numbers')
add('type-seed-float', base(seed='seed = [1.5]'), 5, 'seed must be integers')
add('type-arch-integer', base(arch='arch = [1]'), 6, 'arch must be strings')
add('type-arch-scalar', base(arch='arch = "bel"'), 6, 'axis must be an array')
add('type-maps-nested', base(maps='maps = [[5]]'), 3, 'nested array')
add('type-grid-not-table', ['name = "h"', 'grid = 5'], 2, '[grid] must be a table')
add('type-grid-array-of-tables', ['name = "h"', '[[grid]]', 'maps = [5]'], 2, '[[grid]] is not a table')
add('type-trajectories-string', g(['[planner]', 'trajectories = "4"']), 8, 'integer expected')
add('type-max-epochs-float', g(['[training]', 'max_epochs = 3.5']), 8, 'integer expected')
add('type-occlusion-string', g(['[view]', 'occlusion = "yes"']), 8, 'bool expected')
add('type-paired-integer', g(['[analysis]', 'paired = 1']), 8, 'bool expected')
add('type-description-integer', BASE[:1] + ['description = 5'] + BASE[1:], 2, 'string expected')
add('type-root-seed-string', BASE[:1] + ['root_seed = "5"'] + BASE[1:], 2, 'integer expected')
add('type-milestones-scalar', g(['[training]', 'milestones = 2']), 8, 'array expected')
add('type-rollout-integer', g(['[planner]', 'rollout = 1']), 8, 'string expected')
add('type-planner-not-table', g(['planner = 5']), 7, '[planner] must be a table')
# --- ranges
add('range-lr-zero', base(lr='lr = [0]'), 4, 'lr must be > 0')
add('range-lr-negative', base(lr='lr = [-0.001]'), 4, 'lr must be > 0')
add('range-lr-above-one', base(lr='lr = [2]'), 4, 'lr must be <= 1')
add('range-lr-1e308', base(lr='lr = [1e308]'), 4, 'lr must be <= 1')
add('range-lr-subnormal', base(lr='lr = [1e-320]'), 4, 'lr too small')
add('range-lr-inf', base(lr='lr = [inf]'), 4, 'lr must be finite')
add('range-lr-nan', base(lr='lr = [nan]'), 4, 'lr must be finite')
add('range-maps-zero', base(maps='maps = [0]'), 3, 'maps >= 1')
add('range-maps-negative', base(maps='maps = [-1]'), 3, 'maps >= 1')
add('range-maps-huge', base(maps='maps = [10000000]'), 3, 'maps <= 10^6')
add('range-seed-negative', base(seed='seed = [-1]'), 5, 'seed >= 0')
add('range-root-seed-negative', BASE[:1] + ['root_seed = -5'] + BASE[1:], 2, 'root_seed >= 0')
add('range-trajectories-zero', g(['[planner]', 'trajectories = 0']), 8, 'trajectories >= 1')
add('range-trajectories-million', g(['[planner]', 'trajectories = 1000000']), 8, 'trajectories bounded')
add('range-test-maps-million', g(['[planner]', 'test_maps = 1000000']), 8, 'test_maps bounded')
add('range-discount-zero', g(['[planner]', 'discount = 0']), 8, 'discount > 0')
add('range-discount-above-one', g(['[planner]', 'discount = 1.5']), 8, 'discount <= 1')
add('range-detection-zero', g(['[planner]', 'detection = 0']), 8, 'detection > 0')
add('range-gamma-zero', g(['[training]', 'gamma = 0']), 8, 'gamma > 0')
add('range-batch-zero', g(['[training]', 'batch = 0']), 8, 'batch >= 1')
add('range-l2-negative', g(['[training]', 'l2 = -1']), 8, 'l2 >= 0')
add('range-width-two', g(['[map]', 'width = 2']), 8, 'width >= 3')
add('range-segments-inverted', g(['[map]', 'min_segments = 5', 'max_segments = 2']), 9, 'max < min')
add('range-epochs-inverted', g(['[training]', 'min_epochs = 5', 'max_epochs = 3']), 9, 'max < min')
add('range-alpha-one', g(['[analysis]', 'alpha = 1']), 8, 'alpha < 1')
add('range-val-maps-all', g(['[training]', 'validation_maps = 5']), 8, 'validation_maps < smallest maps')
add('range-milestones-decreasing', g(['[training]', 'milestones = [3, 2]']), 8, 'strictly increasing')
add('range-simulations-zero', base(maps='maps = [5]') + ['test_agents = [0]'], 7, 'test_agents >= 1')
# --- sizes
add('size-maps-empty', base(maps='maps = []'), 3, 'empty axis')
add('size-seed-repeated', base(seed='seed = [1, 1]'), 5, 'repeated axis value')
add('size-name-100kb', base(name='name = "' + 'a' * 100000 + '"'), 1, 'name longer than 64')
add('size-name-65', base(name='name = "' + 'a' * 65 + '"'), 1, 'name longer than 64')
# --- names
add('name-dotdot', base(name='name = ".."'), 1, 'parent folder')
add('name-dot', base(name='name = "."'), 1, 'this folder')
add('name-empty', base(name='name = ""'), 1, 'empty')
add('name-slash', base(name='name = "a/b"'), 1, 'path separator')
add('name-parent-path', base(name='name = "../x"'), 1, 'path separator')
add('name-hidden', base(name='name = ".hidden"'), 1, 'hidden folder')
add('name-space', base(name='name = "a b"'), 1, 'space')
add('name-non-ascii', base(name='name = "caf\u00e9"'), 1, 'non-ASCII letter')
add('name-escaped-nul', base(name='name = "a\\u0000b"'), 1, 'NUL')
add('name-newline', base(name='name = "a\\nb"'), 1, 'newline')
add('name-backslash', base(name='name = "a\\\\b"'), 1, 'backslash')
# --- keys
add('key-unknown-top', BASE + ['bogus = 1'], 7, 'unknown key')
add('key-unknown-axis', BASE + ['bogus = [1]'], 7, 'unknown axis')
add('key-unknown-planner', g(['[planner]', 'bogus = 1']), 8, 'unknown setting')
add('key-unknown-analysis', g(['[analysis]', 'bogus = 1']), 8, 'unknown key')
add('key-missing-name', BASE[1:], 0, 'name missing (reported at line 1)')
add('key-missing-grid', ['name = "h"'], 0, '[grid] missing (reported at line 1)')
add('key-missing-lr', [BASE[0], BASE[1], BASE[2], BASE[4], BASE[5]], 2, 'grid.lr missing')
add('key-set-twice', BASE + ['validation_maps = [1]', '[training]', 'validation_maps = 1'], 7, 'set in [grid] and [training]')
add('key-list-setting-as-axis', BASE + ['milestones = [2]'], 7, 'array setting as axis')
add('key-rollout-unknown', g(['[planner]', 'rollout = "bogus"']), 8, 'unknown choice')
add('key-arch-unknown', base(arch='arch = ["cnn"]'), 6, 'unknown arch')
add('key-old-spelling-reg-reduction', g(['[training]', 'reg_reduction = "sum"']), 8, 'renamed: training.reduction')
add('key-old-spelling-val-maps-axis', BASE + ['val_maps = [1]'], 7, 'renamed: training.validation_maps')

out = 'tests/data/hostile'
for f in os.listdir(out):
    if f.endswith('.toml'):
        os.remove(os.path.join(out, f))
manifest = []
for i, (slug, lines, line, why) in enumerate(cases, 1):
    text = '# hostile: expect exit 2 at line %d: %s\n' % (line + 1, why) + '\n'.join(lines) + '\n'
    with open(os.path.join(out, '%02d-%s.toml' % (i, slug)), 'wb') as f:
        f.write(text.encode('utf-8'))
    manifest.append('%02d-%s.toml\t%d' % (i, slug, line + 1))
# --- encodings: raw bytes
enc = [
    ('encoding-nul-byte', b'name = "h\x00"\n', 2, 'NUL byte'),
    ('encoding-invalid-utf8', b'name = "h\xff\xfe"\n', 2, 'invalid UTF-8'),
    ('encoding-overlong-utf8', b'name = "\xc0\xaf"\n', 2, 'overlong UTF-8'),
    ('encoding-utf16', '\ufeffname = "h"\n'.encode('utf-16-le'), 1, 'UTF-16 file'),
    ('encoding-lone-surrogate', b'name = "\xed\xa0\x80"\n', 2, 'UTF-8 surrogate'),
]
n = len(cases)
for j, (slug, body, line, why) in enumerate(enc, n + 1):
    head = b'' if slug == 'encoding-utf16' else ('# hostile: expect exit 2 at line %d: %s\n' % (line, why)).encode()
    rest = b'[grid]\nmaps = [5]\nlr = [0.001]\nseed = [1]\narch = ["bel"]\n'
    if slug == 'encoding-utf16':
        rest = rest.decode().encode('utf-16-le')
    with open(os.path.join(out, '%02d-%s.toml' % (j, slug)), 'wb') as f:
        f.write(head + body + rest)
    manifest.append('%02d-%s.toml\t%d' % (j, slug, line))
# --- the chaos round of issue 28: nesting that overflowed toml++'s stack,
# values that failed every attempt of their jobs, a key echoed whole
chaos = []
chaos.append(('nesting-dotted-header-50000', BASE + ['[' + '.'.join(['a'] * 50000) + ']'], 7, 'SIGSEGV in toml++'))
chaos.append(('nesting-dotted-key-50000', g(['[training]', '.'.join(['a'] * 50000) + ' = 1']), 8, 'SIGSEGV in toml++'))
chaos.append(('nesting-arrays-300', g(['[training]', 'x = ' + '[' * 300 + ']' * 300]), 8, 'arrays nested 300 deep'))
chaos.append(('range-l1-1e308', g(['[training]', 'l1 = 1e308']), 8, 'l1 beyond the largest float'))
chaos.append(('range-l2-axis-1e300', BASE + ['l2 = [1e300]'], 7, 'l2 beyond the largest float'))
chaos.append(('range-walls-1000', g(['[map]', 'min_segments = 1000', 'max_segments = 1000', 'min_columns = 1000', 'max_columns = 1000']), 10, 'no 11x11 map holds them'))
chaos.append(('size-key-200kb', g(['[planner]', 'x' * 200000 + ' = 1']), 8, 'key echoed whole'))
for k, (slug, lines, line, why) in enumerate(chaos, n + len(enc) + 1):
    text = '# hostile: expect exit 2 at line %d: %s\n' % (line + 1, why) + '\n'.join(lines) + '\n'
    with open(os.path.join(out, '%02d-%s.toml' % (k, slug)), 'wb') as f:
        f.write(text.encode('utf-8'))
    manifest.append('%02d-%s.toml\t%d' % (k, slug, line + 1))
with open(os.path.join(out, 'expected.tsv'), 'w') as f:
    f.write('# file<TAB>line every error message must name (FILE:LINE); made by generate.py\n')
    f.write('\n'.join(manifest) + '\n')
print(n + len(enc) + len(chaos), 'files')

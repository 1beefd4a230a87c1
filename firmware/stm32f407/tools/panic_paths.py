#!/usr/bin/env python3
"""Lists the panic functions reachable by direct calls from an interrupt
handler of the release image (a developer's check, not part of CI).

    llvm-objdump -d --no-show-raw-insn -C \
        target/thumbv7em-none-eabihf/release/delta-firmware-stm32f407 \
      | python3 tools/panic_paths.py TIM7

Prints how many functions the handler reaches and, for every reachable
panic entry point, the call chain back to the handler. Indirect calls
(function pointers, vtables) are not followed.
"""
import re,sys,collections
funcs={}; cur=None; calls=collections.defaultdict(set)
hdr=re.compile(r'^([0-9a-f]{8}) <(.*)>:$')
br=re.compile(r'\b(bl|b\.w|b|blx|beq\.w|bne\.w|bhs\.w|blo\.w|bhi\.w|bls\.w|bge\.w|blt\.w|bgt\.w|ble\.w|bmi\.w|bpl\.w)\s+0x[0-9a-f]+ <([^>+]*)(\+0x[0-9a-f]+)?>')
for line in sys.stdin:
    m=hdr.match(line)
    if m:
        name=m.group(2)
        if name.startswith('$'): continue
        cur=name; continue
    if cur:
        for mm in br.finditer(line):
            tgt=mm.group(2)
            if tgt!=cur and not tgt.startswith('$'): calls[cur].add(tgt)
root=sys.argv[1]
seen={root:None}; q=[root]
while q:
    f=q.pop()
    for g in calls.get(f,()):
        if g not in seen: seen[g]=f; q.append(g)
bad=[f for f in seen if re.search(r'panic|unwrap_failed|expect_failed|slice_index|slice_end_index|slice_start_index|bounds_check|assert_failed|unreachable|rust_begin_unwind', f)]
print(len(seen),"functions reachable from",root)
for b in sorted(bad):
    path=[]; x=b
    while x is not None: path.append(x); x=seen[x]
    print("PANIC PATH:", " <- ".join(p[:90] for p in path[:8]))

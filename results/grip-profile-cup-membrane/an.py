import csv,sys
for path in sys.argv[1:]:
    rows=list(csv.DictReader(open(path)))
    for mark in ['before_pull','holding_force']:
        sel=[r for r in rows if mark in r['mark']]
        if not sel: continue
        print(f"== {path} {mark} t={sel[0]['time_s']} phase={sel[0]['phase']}")
        tot=[0,0,0]
        for r in sel:
            fn=float(r['normal_force_n']); fz=float(r['force_z_n']); fr=float(r['friction_z_n'])
            if fn==0 and fz==0: continue
            tot[0]+=fn; tot[1]+=fz; tot[2]+=fr
            print(f"  {r['polar_from_deg']:>4}-{r['polar_to_deg']:>4} deg  N {fn:8.3f}  p {float(r['pressure_pa'])/1e3:8.2f} kPa  Fz {fz:8.3f}  friction_z {fr:8.3f}  normal_z {fz-fr:8.3f}")
        print(f"  total N {tot[0]:.3f} Fz {tot[1]:.3f} friction_z {tot[2]:.3f} normal_z {tot[1]-tot[2]:.3f}")

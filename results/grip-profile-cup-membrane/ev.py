import csv,sys,collections
path=sys.argv[1]; sig=sys.argv[2]
dp={}
for r in csv.DictReader(open(sig)): dp[round(float(r['time_s']),6)]=(float(r['pressure_difference_pa']),float(r['force_z_n']),float(r['wrap_angle_deg']))
per=collections.OrderedDict()
for r in csv.DictReader(open(path)):
    t=float(r['time_s']); per.setdefault(t,[0.0]*18)
    per[t][int(r['band'])]=float(r['normal_force_n'])
ts=list(per)
step=max(1,len(ts)//14)
print("time_s   dp_kPa  load_N  wrap  | normal force by band group (deg): 0-30 30-50 50-70 70-90 90+")
for t in ts[::step]+[ts[-1]]:
    b=per[t]; d=dp.get(round(t,6),(float('nan'),)*3)
    print(f"{t:.4f} {d[0]/1e3:7.1f} {d[1]:7.2f} {d[2]:6.1f} | {sum(b[0:3]):7.2f} {sum(b[3:5]):7.2f} {sum(b[5:7]):7.2f} {sum(b[7:9]):7.2f} {sum(b[9:]):7.2f}")

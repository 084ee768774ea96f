"""The rule of docs/lopo_settings_notes.md, applied to its two reports: the plus network's
PCA weight and mirror averaging, from the interior-gap RMSE tables of docs/lopo_settings_cmu01.md
and docs/lopo_settings_hdm05bd.md. Run from the repository root: python3 tools/lopo_rule.py"""
def table(path):
    s=open(path).read().split('### RMSE (cm, 3-D error')[1].split('###')[0]
    lines=[l for l in s.splitlines() if l.startswith('|')]
    head=[h.strip() for h in lines[0].split('|')[1:-1]]
    rows={}
    for l in lines[2:]:
        c=[x.strip(' *') for x in l.split('|')[1:-1]]
        rows[c[0]]={head[i]:float(c[i]) for i in range(1,len(c))}
    return rows
docs={'A':('docs/lopo_settings_cmu01.md','assets/lopo/without_cmu01'),'B':('docs/lopo_settings_hdm05bd.md','assets/lopo/without_hdm05bd')}
long=['continuous:500','continuous:1000','continuous:1500','continuous:2000','occlusion:10','occlusion:20']
def mean_ratio(mirror,w,levels):
    vals=[]
    for k,(p,d) in docs.items():
        t=table(p)
        col=f'rgn-tpr@{d}:{mirror}+bones+pca={w}'
        for lv in levels:
            vals.append(t[lv][col]/t[lv]['pca-seeded'])
    return sum(vals)/len(vals)
alll=list(table(docs['A'][0]).keys())
for w in ['0','0.25','0.5']:
    print('mirror w',w,'six-level mean ratio',round(mean_ratio('mirror',w,long),4),' nomirror',round(mean_ratio('nomirror',w,long),4))
best=min(['0','0.25','0.5'],key=lambda w:mean_ratio('mirror',w,long))
m=mean_ratio('mirror',best,alll); n=mean_ratio('nomirror',best,alll)
print('w*',best,'ten-level mirror',round(m,4),'nomirror',round(n,4),'mirror kept' if m<=0.98*n else 'mirror off')

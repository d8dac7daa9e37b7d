"""The README's layout and the topic tables are checked against the tree: every module of
src/ is named in the layout, every path the layout names exists, and every recorded topic of
the contract is in the README's and docs/hardware_contract.md's topic tables."""
import os
import re

from helpers.cli import ROOT


def _layout() -> str:
    text = open(os.path.join(ROOT, 'README.md'), encoding='utf-8').read()
    start = text.index('## Layout')
    return text[start:text.index('```', text.index('```', start) + 3)]


def test_readme_layout_names_every_module_of_the_tree():
    layout = _layout()
    missing = []
    for pkg in sorted(os.listdir(os.path.join(ROOT, 'src'))):
        inner = os.path.join(ROOT, 'src', pkg, pkg)
        if not os.path.isdir(inner):
            continue
        for name in sorted(os.listdir(inner)):
            if name.endswith('.py') and name != '__init__.py' and name not in layout:
                missing.append(f'{pkg}/{name}')
    assert not missing, f'README layout lacks: {missing}'


def test_paths_in_the_readme_layout_exist():
    for line in _layout().splitlines():
        m = re.match(r'^\s*((?:src|docs|tools|tests|bags)/[\w./*-]+|[\w.-]+\.(?:md|in|meta))\s', line)
        if m and '*' not in m.group(1):
            assert os.path.exists(os.path.join(ROOT, m.group(1))), m.group(1)


def test_every_recorded_topic_is_in_the_topic_tables():
    from xytable_contract.topics import RIG_TOPIC_TYPES
    readme = open(os.path.join(ROOT, 'README.md'), encoding='utf-8').read()
    contract = open(os.path.join(ROOT, 'docs', 'hardware_contract.md'), encoding='utf-8').read()
    for topic in RIG_TOPIC_TYPES:
        name = topic if topic in ('/clock', '/diagnostics') else topic.lstrip('/')
        assert f'`{name}`' in readme, topic
        if topic not in ('/trajectory/reference', '/controller/state', '/parameter_changes',
                         '/joint_states', '/table/position', '/trajectory/reference_point',
                         '/trajectory/path'):          # not the hardware's
            assert f'`{name}`' in contract, topic


def test_the_contract_lists_the_shared_hardware_parameters():
    from xytable_contract.params import HARDWARE_PARAMS
    text = open(os.path.join(ROOT, 'docs', 'hardware_contract.md'), encoding='utf-8').read()
    para = text[text.index('- Parameters shared by both'):text.index('- A managed (lifecycle) node')]
    assert re.findall(r'`([a-z_]+)`', para.split('):', 1)[1].split('.', 1)[0]) == \
        [p.name for p in HARDWARE_PARAMS]


def test_the_contract_lists_the_hardware_status_keys():
    from xytable_contract.codes import HARDWARE_KEYS
    text = open(os.path.join(ROOT, 'docs', 'hardware_contract.md'), encoding='utf-8').read()
    para = text[text.index('- /diagnostics keys of both'):]
    para = para[para.index('):') + 2:para.index('; the emulator adds')]
    assert re.findall(r'`([a-z_]+)`', para) == list(HARDWARE_KEYS)


def test_the_sros2_policy_lets_only_the_controller_publish_setpoints():
    """docs/security/xytable_policy.xml (not loadable here: no DDS Security in the wheels):
    every topic it names is one of the rig's, and table/setpoint is published by the
    controller's enclave alone."""
    import xml.etree.ElementTree as ET
    from xytable_contract import topics
    known = {t.lstrip('/') for t in topics.RIG_TOPIC_TYPES} | {
        topics.RECORDER_PROGRESS_TOPIC, topics.REFERENCE_REQUEST_TOPIC, topics.PAUSED_TOPIC,
        topics.HARDWARE_TRANSITION_TOPIC, '~/transition_event'}
    root = ET.parse(os.path.join(ROOT, 'docs', 'security', 'xytable_policy.xml')).getroot()
    publishers = {}
    for enclave in root.iter('enclave'):
        for group in enclave.iter('topics'):
            for topic in group.iter('topic'):
                assert topic.text in known, topic.text
                if group.get('publish') == 'ALLOW':
                    publishers.setdefault(topic.text, set()).add(enclave.get('path'))
    assert publishers[topics.SETPOINT_TOPIC] == {'/xytable/controller'}
    assert publishers[topics.ENCODER_TOPIC] == {'/xytable/hardware'}


def _figure(text: str, pattern: str) -> float:
    m = re.search(pattern, text)
    assert m, pattern
    return float(m.group(1))


def test_the_error_figures_quoted_in_readme_and_controller_yaml_are_the_reproductions():
    """The following-error row of the README's fault table and controller.yaml's comment quote
    PD's and the adaptive run's first-cycle y max: docs/reproduction/results.json's, rounded."""
    import json
    results = json.load(open(os.path.join(ROOT, 'docs', 'reproduction', 'results.json')))
    cycle1 = {case: next(r['y_max_mm'] for r in results['cases'][case]['per_cycle_encoder']
                         if r['cycle'] == 1) for case in ('pd', 'full-unknown-adaptive')}
    readme = open(os.path.join(ROOT, 'README.md'), encoding='utf-8').read()
    yaml_text = open(os.path.join(ROOT, 'src', 'xytable_control', 'config', 'controller.yaml'),
                     encoding='utf-8').read()
    for text in (readme, yaml_text):
        assert _figure(text, r'PD peaks at ~(\d+) mm') == round(cycle1['pd'])
        assert _figure(text, r'from 0 % at ~(\d+) mm') == round(cycle1['full-unknown-adaptive'])


def test_benchmarks_and_the_realtime_study_are_their_committed_results():
    """BENCHMARKS.md and docs/realtime_study.md are exactly what their generators make of the
    results of one invocation each (docs/bench/*.json): no number or claim without a result."""
    import json
    from xytable_bringup.bench.report import benchmarks_document
    from xytable_bringup.bench.study_report import study_document
    for doc, results, make in (('BENCHMARKS.md', 'bench.json', benchmarks_document),
                               (os.path.join('docs', 'realtime_study.md'), 'realtime_study.json',
                                study_document)):
        res = json.load(open(os.path.join(ROOT, 'docs', 'bench', results), encoding='utf-8'))
        # one invocation on one named commit, measured from a clean tree
        assert res['commit'] != 'unknown' and '+changes' not in res['commit'], res['commit']
        assert res['command'].startswith('./xytable bench') and '--quick' not in res['command']
        text = open(os.path.join(ROOT, doc), encoding='utf-8').read()
        assert text == make(res), f'{doc} is not generated from docs/bench/{results}'


def test_the_committed_reports_are_their_results():
    """docs/reproduction, docs/adaptation and docs/rig: each report.md is what its generator
    makes of the results.json beside it (no hand-typed number)."""
    import json
    from xytable_bringup.experiments.rig_report import report_md as rig_md
    from xytable_bringup.experiments.reproduce_report import report_md as reproduction_md
    from xytable_bringup.experiments.study_report import markdown as study_md

    def load(folder):
        docs = os.path.join(ROOT, 'docs', folder)
        with open(os.path.join(docs, 'results.json'), encoding='utf-8') as fh:
            res = json.load(fh)
        return res, open(os.path.join(docs, 'report.md'), encoding='utf-8').read()
    res, text = load('reproduction')
    assert text == reproduction_md(res)
    res, text = load('rig')
    assert text == rig_md(res)
    res, text = load('adaptation')
    pngs = ['stability_map.png', 'floor_ablation.png']             # study_report.figures()
    assert text == study_md(res['ablation'], res['adaptation'], 20, pngs), 'docs/adaptation'

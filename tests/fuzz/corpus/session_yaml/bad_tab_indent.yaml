cameras:
	- name: a
